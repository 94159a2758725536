//! Syntax only: the tokens of a `model!` block parsed into a tree whose nodes
//! keep the user's spans. No name resolution or checking happens here; that is
//! [`crate::check`]. Alternatives are parsed with `Lookahead1`, so a wrong token
//! reports "expected one of ..." at that token.

use proc_macro2::Span;
use syn::parse::{Parse, ParseStream};
use syn::{Attribute, Ident, Token, Visibility, bracketed, parenthesized};

/// Keywords of the DSL.
pub mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(hyper);
    syn::custom_keyword!(data);
    syn::custom_keyword!(new_cluster);
}

/// The first and last span of a node, so an error underlines all of it.
#[derive(Debug, Clone, Copy)]
pub struct Range {
    /// Span of the first token.
    pub first: Span,
    /// Span of the last token.
    pub last: Span,
}

impl Range {
    /// A range of one token.
    pub fn one(s: Span) -> Self {
        Self { first: s, last: s }
    }
    /// From the first of `self` to the last of `other`.
    pub fn to(self, other: Range) -> Self {
        Self {
            first: self.first,
            last: other.last,
        }
    }
    /// An error spanning the range.
    pub fn error(self, msg: impl std::fmt::Display) -> syn::Error {
        let mut ts = proc_macro2::TokenStream::new();
        let mut a = proc_macro2::Punct::new('<', proc_macro2::Spacing::Alone);
        a.set_span(self.first);
        let mut b = proc_macro2::Punct::new('>', proc_macro2::Spacing::Alone);
        b.set_span(self.last);
        ts.extend([
            proc_macro2::TokenTree::Punct(a),
            proc_macro2::TokenTree::Punct(b),
        ]);
        syn::Error::new_spanned(ts, msg)
    }
}

/// `model!` input: doc comments, visibility, `model Name { statements }`.
pub struct ModelInput {
    /// Outer attributes (doc comments are copied onto the generated sampler).
    pub attrs: Vec<Attribute>,
    /// Visibility of the generated items.
    pub vis: Visibility,
    /// The model's name.
    pub name: Ident,
    /// The statements, in order.
    pub stmts: Vec<Stmt>,
}

/// One statement of the model body.
pub enum Stmt {
    /// `hyper a: f64 = 1.0, w[j]: f64 = 1.0;`
    Hyper(Vec<HyperItem>),
    /// `data y, x;`
    Data(Vec<Ident>),
    /// `lhs ~ Dist(args);` or `c[i] ~ DirichletProcess(alpha) { ... }`
    Sample(Sample),
    /// `new_cluster = Plugin(args);`
    NewCluster(Ident, Call),
    /// `crate = path;`: where the runtime lives (default `::dpmm`).
    Crate(syn::Path),
}

/// `name[: ty] [= default]`, optionally per feature `name[j]`.
pub struct HyperItem {
    /// Name.
    pub name: Ident,
    /// Per-feature index (`w[j]`).
    pub index: Option<Ident>,
    /// Declared type (only `f64` is meaningful; others are rejected by checks).
    pub ty: Option<Ident>,
    /// Default value.
    pub default: Option<Expr>,
}

/// `lhs[index] ~ Dist(args) [{ block }]`.
pub struct Sample {
    /// Left-hand name.
    pub lhs: Ident,
    /// Its index, if any.
    pub index: Option<Index>,
    /// The distribution.
    pub dist: Call,
    /// A nested block (only for `DirichletProcess`).
    pub block: Option<Vec<Sample>>,
    /// The whole statement.
    pub range: Range,
}

/// `Name` or `Name(arg, ...)`.
pub struct Call {
    /// Name of the distribution or plug-in.
    pub name: Ident,
    /// Arguments (`None` when written without parentheses).
    pub args: Option<Vec<Expr>>,
    /// From the name to the closing parenthesis.
    pub range: Range,
}

/// An index: `[j]` or `[c[i]]`.
#[derive(Clone)]
pub enum Index {
    /// `[j]`
    Var(Ident),
    /// `[c[i]]`
    Nested(Ident, Ident),
}

impl Index {
    /// The whole index.
    pub fn range(&self) -> Range {
        match self {
            Index::Var(i) => Range::one(i.span()),
            Index::Nested(a, b) => Range::one(a.span()).to(Range::one(b.span())),
        }
    }
}

/// Binary operators of the expression language.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Op {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
}

/// An arithmetic expression over numbers, names and indexed names.
#[derive(Clone)]
pub enum Expr {
    /// A numeric literal.
    Num(f64, Span),
    /// A name, optionally indexed.
    Name(Ident, Option<Index>),
    /// `a op b`.
    Bin(Box<Expr>, Op, Box<Expr>),
    /// `-a`.
    Neg(Box<Expr>, Span),
    /// `(a)`.
    Paren(Box<Expr>, Range),
}

impl Expr {
    /// The whole expression.
    pub fn range(&self) -> Range {
        match self {
            Expr::Num(_, s) => Range::one(*s),
            Expr::Name(n, None) => Range::one(n.span()),
            Expr::Name(n, Some(i)) => Range::one(n.span()).to(i.range()),
            Expr::Bin(a, _, b) => a.range().to(b.range()),
            Expr::Neg(a, s) => Range::one(*s).to(a.range()),
            Expr::Paren(_, r) => *r,
        }
    }
}

impl Parse for ModelInput {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        input.parse::<kw::model>()?;
        let name: Ident = input.parse()?;
        let body;
        syn::braced!(body in input);
        let mut stmts = Vec::new();
        while !body.is_empty() {
            stmts.push(body.parse()?);
        }
        if !input.is_empty() {
            return Err(input.error("unexpected tokens after the model block"));
        }
        Ok(Self {
            attrs,
            vis,
            name,
            stmts,
        })
    }
}

impl Parse for Stmt {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let la = input.lookahead1();
        if la.peek(kw::hyper) {
            input.parse::<kw::hyper>()?;
            let items =
                syn::punctuated::Punctuated::<HyperItem, Token![,]>::parse_separated_nonempty(
                    input,
                )?;
            input.parse::<Token![;]>()?;
            Ok(Stmt::Hyper(items.into_iter().collect()))
        } else if la.peek(kw::data) {
            input.parse::<kw::data>()?;
            let names =
                syn::punctuated::Punctuated::<Ident, Token![,]>::parse_separated_nonempty(input)?;
            input.parse::<Token![;]>()?;
            Ok(Stmt::Data(names.into_iter().collect()))
        } else if la.peek(kw::new_cluster) {
            let kw: kw::new_cluster = input.parse()?;
            input.parse::<Token![=]>()?;
            let call: Call = input.parse()?;
            input.parse::<Token![;]>()?;
            Ok(Stmt::NewCluster(Ident::new("new_cluster", kw.span), call))
        } else if la.peek(Token![crate]) {
            input.parse::<Token![crate]>()?;
            input.parse::<Token![=]>()?;
            let path: syn::Path = input.parse()?;
            input.parse::<Token![;]>()?;
            Ok(Stmt::Crate(path))
        } else if la.peek(Ident) {
            Ok(Stmt::Sample(input.parse()?))
        } else {
            Err(la.error())
        }
    }
}

impl Parse for HyperItem {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name: Ident = input.parse()?;
        let index = if input.peek(syn::token::Bracket) {
            let inner;
            bracketed!(inner in input);
            Some(inner.parse()?)
        } else {
            None
        };
        let ty = if input.peek(Token![:]) {
            input.parse::<Token![:]>()?;
            Some(input.parse()?)
        } else {
            None
        };
        let default = if input.peek(Token![=]) {
            input.parse::<Token![=]>()?;
            Some(input.parse()?)
        } else {
            None
        };
        Ok(Self {
            name,
            index,
            ty,
            default,
        })
    }
}

impl Parse for Sample {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let lhs: Ident = input.parse()?;
        let index = if input.peek(syn::token::Bracket) {
            let inner;
            bracketed!(inner in input);
            Some(parse_index(&inner)?)
        } else {
            None
        };
        input.parse::<Token![~]>()?;
        let dist: Call = input.parse()?;
        let mut range = Range::one(lhs.span()).to(dist.range);
        let block = if input.peek(syn::token::Brace) {
            let inner;
            let br = syn::braced!(inner in input);
            range.last = br.span.close();
            let mut v = Vec::new();
            while !inner.is_empty() {
                v.push(inner.parse()?);
            }
            Some(v)
        } else {
            input.parse::<Token![;]>()?;
            None
        };
        Ok(Self {
            lhs,
            index,
            dist,
            block,
            range,
        })
    }
}

impl Parse for Call {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name: Ident = input.parse()?;
        let mut range = Range::one(name.span());
        let args = if input.peek(syn::token::Paren) {
            let inner;
            let p = parenthesized!(inner in input);
            range.last = p.span.close();
            let a = syn::punctuated::Punctuated::<Expr, Token![,]>::parse_terminated(&inner)?;
            Some(a.into_iter().collect())
        } else {
            None
        };
        Ok(Self { name, args, range })
    }
}

fn parse_index(input: ParseStream) -> syn::Result<Index> {
    let a: Ident = input.parse()?;
    if input.peek(syn::token::Bracket) {
        let inner;
        bracketed!(inner in input);
        let b: Ident = inner.parse()?;
        Ok(Index::Nested(a, b))
    } else {
        Ok(Index::Var(a))
    }
}

impl Parse for Index {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        parse_index(input)
    }
}

impl Parse for Expr {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        parse_sum(input)
    }
}

fn parse_sum(input: ParseStream) -> syn::Result<Expr> {
    let mut e = parse_product(input)?;
    loop {
        let op = if input.peek(Token![+]) {
            input.parse::<Token![+]>()?;
            Op::Add
        } else if input.peek(Token![-]) {
            input.parse::<Token![-]>()?;
            Op::Sub
        } else {
            return Ok(e);
        };
        let r = parse_product(input)?;
        e = Expr::Bin(Box::new(e), op, Box::new(r));
    }
}

fn parse_product(input: ParseStream) -> syn::Result<Expr> {
    let mut e = parse_unary(input)?;
    loop {
        let op = if input.peek(Token![*]) {
            input.parse::<Token![*]>()?;
            Op::Mul
        } else if input.peek(Token![/]) {
            input.parse::<Token![/]>()?;
            Op::Div
        } else {
            return Ok(e);
        };
        let r = parse_unary(input)?;
        e = Expr::Bin(Box::new(e), op, Box::new(r));
    }
}

fn parse_unary(input: ParseStream) -> syn::Result<Expr> {
    if input.peek(Token![-]) {
        let m: Token![-] = input.parse()?;
        let e = parse_unary(input)?;
        return Ok(Expr::Neg(Box::new(e), m.span));
    }
    let la = input.lookahead1();
    if la.peek(syn::LitFloat) {
        let l: syn::LitFloat = input.parse()?;
        Ok(Expr::Num(l.base10_parse()?, l.span()))
    } else if la.peek(syn::LitInt) {
        let l: syn::LitInt = input.parse()?;
        Ok(Expr::Num(l.base10_parse::<f64>()?, l.span()))
    } else if la.peek(Ident) {
        let n: Ident = input.parse()?;
        let idx = if input.peek(syn::token::Bracket) {
            let inner;
            bracketed!(inner in input);
            Some(parse_index(&inner)?)
        } else {
            None
        };
        Ok(Expr::Name(n, idx))
    } else if la.peek(syn::token::Paren) {
        let inner;
        let p = parenthesized!(inner in input);
        let e = parse_sum(&inner)?;
        Ok(Expr::Paren(
            Box::new(e),
            Range {
                first: p.span.open(),
                last: p.span.close(),
            },
        ))
    } else {
        Err(la.error())
    }
}
