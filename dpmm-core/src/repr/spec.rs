//! A short text grammar for a feature library, for the command line
//! (`dpmm fit --features ...`, issue 5).
//!
//! The grammar is documented on [`FeatureSpec`].

use super::PotentialField;
use super::features::{self, Anchor, Bump, Distance, FeatureExt, FeatureRef};
use crate::error::{DpmmError, Result};
use std::fmt;

/// One item of a [`FeatureSpec`] (see there for the grammar).
#[derive(Debug, Clone, PartialEq)]
pub enum SpecItem {
    /// `poly:DEG`.
    Poly {
        /// Largest total degree.
        degree: u32,
    },
    /// `rbf-grid:NxM[:width=W][:lo=..][:hi=..]`.
    RbfGrid {
        /// Centres per dimension.
        counts: Vec<usize>,
        /// Gaussian width (default: the grid spacing).
        width: Option<f64>,
        /// Lower corner of the box (one value, or one per dimension; default 0).
        lo: Option<Vec<f64>>,
        /// Upper corner of the box (one value, or one per dimension; default 1).
        hi: Option<Vec<f64>>,
    },
    /// `distance:P`.
    Distance {
        /// The fixed point.
        point: Vec<f64>,
    },
    /// `bump:P[:a=A]`.
    Bump {
        /// The fixed point.
        point: Vec<f64>,
        /// The rate `a`.
        a: f64,
    },
    /// `products[:squares]`.
    Products {
        /// Whether to include the squares `phi_i^2`.
        squares: bool,
    },
}

/// A parsed feature specification: a list of [`SpecItem`]s that builds a
/// [`PotentialField`]. [`Display`](fmt::Display) writes the canonical form,
/// which parses back to the same value.
///
/// # Grammar
///
/// ```text
/// spec    := item ("," item)*                 (whitespace around items is ignored)
/// item    := "poly:" DEG                      all monomials of total degree <= DEG (constant included)
///          | "rbf-grid:" COUNTS (":" gopt)*   a grid of Gaussian attractors
///          | "distance:" POINT                ||p - POINT||
///          | "bump:" POINT (":a=" NUM)?       exp(-a ||p - POINT||^2), a defaults to 1
///          | "products" (":squares")?         pairwise products of all features listed before it
/// COUNTS  := INT ("x" INT)*                   one count per controlled dimension, e.g. 8x8
/// gopt    := "width=" NUM                     Gaussian width w, a = 1 / (2 w^2); default: the grid
///                                             spacing of the first dimension ((hi - lo) / (n - 1),
///                                             or hi - lo for a single centre)
///          | "lo=" POINT | "hi=" POINT        the box; one value for all dimensions or one per
///                                             dimension; default lo=0, hi=1 (the unit box that
///                                             `--normalize` maps the data into)
/// POINT   := NUM (";" NUM)*                   one coordinate per controlled dimension
/// ```
///
/// `p` is the vector of controlled coordinates (by default the whole state).
/// Features appear in the order of the items; see [`polynomial`],
/// [`gaussian_grid`] and [`pairwise_products`] for the order within an item.
/// Every error is a [`DpmmError::Config`] quoting the token at fault.
///
/// [`polynomial`]: super::features::polynomial
/// [`gaussian_grid`]: super::features::gaussian_grid
/// [`pairwise_products`]: super::features::pairwise_products
///
/// # Example
///
/// ```
/// use dpmm_core::repr::{FeatureSpec, Representation};
/// let spec = FeatureSpec::parse("poly:2,rbf-grid:8x8:width=0.1,distance:0.5;0.5,bump:0.2;0.3:a=4").unwrap();
/// let field = spec.build(2).unwrap();
/// assert_eq!(field.n_features(), 6 + 64 + 1 + 1);
/// assert_eq!(FeatureSpec::parse(&spec.to_string()).unwrap(), spec);
/// // Unknown or malformed items are typed errors quoting the token.
/// let err = FeatureSpec::parse("poly:2,spline:3").unwrap_err();
/// assert!(err.to_string().contains("spline:3"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureSpec {
    items: Vec<SpecItem>,
}

fn bad(token: &str, why: impl fmt::Display) -> DpmmError {
    DpmmError::Config(format!("feature spec item {token:?}: {why}"))
}

fn parse_num(token: &str, s: &str) -> Result<f64> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| bad(token, format!("{s:?} is not a number")))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(token, format!("{s:?} is not finite")))
    }
}

fn parse_point(token: &str, s: &str) -> Result<Vec<f64>> {
    s.split(';').map(|c| parse_num(token, c)).collect()
}

fn fmt_point(p: &[f64]) -> String {
    p.iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(";")
}

impl SpecItem {
    /// Parse one item (no commas).
    pub fn parse(token: &str) -> Result<Self> {
        let token = token.trim();
        let mut parts = token.split(':');
        let kind = parts.next().unwrap_or("");
        let args: Vec<&str> = parts.collect();
        let exactly = |n: usize| {
            if args.len() == n {
                Ok(())
            } else {
                Err(bad(
                    token,
                    format!(
                        "expected {n} argument(s) after {kind:?}, found {}",
                        args.len()
                    ),
                ))
            }
        };
        match kind {
            "poly" => {
                exactly(1)?;
                let degree = args[0].trim().parse().map_err(|_| {
                    bad(
                        token,
                        format!("degree {:?} is not a non-negative integer", args[0]),
                    )
                })?;
                Ok(SpecItem::Poly { degree })
            }
            "distance" => {
                exactly(1)?;
                Ok(SpecItem::Distance {
                    point: parse_point(token, args[0])?,
                })
            }
            "bump" => {
                if args.is_empty() || args.len() > 2 {
                    return Err(bad(token, "expected bump:POINT or bump:POINT:a=NUM"));
                }
                let point = parse_point(token, args[0])?;
                let a = match args.get(1) {
                    None => 1.0,
                    Some(opt) => match opt.split_once('=') {
                        Some(("a", v)) => parse_num(token, v)?,
                        _ => {
                            return Err(bad(
                                token,
                                format!("unknown option {opt:?} (expected a=NUM)"),
                            ));
                        }
                    },
                };
                if a <= 0.0 {
                    return Err(bad(token, format!("rate a = {a} must be > 0")));
                }
                Ok(SpecItem::Bump { point, a })
            }
            "rbf-grid" => Self::parse_grid(token, &args),
            "products" => match args.as_slice() {
                [] => Ok(SpecItem::Products { squares: false }),
                ["squares"] => Ok(SpecItem::Products { squares: true }),
                _ => Err(bad(token, "expected products or products:squares")),
            },
            "" => Err(bad(token, "empty item")),
            other => Err(bad(
                token,
                format!(
                    "unknown feature {other:?} (expected one of poly, rbf-grid, distance, bump, products)"
                ),
            )),
        }
    }

    fn parse_grid(token: &str, args: &[&str]) -> Result<Self> {
        let Some((counts, opts)) = args.split_first() else {
            return Err(bad(
                token,
                "expected rbf-grid:NxM[:width=W][:lo=..][:hi=..]",
            ));
        };
        let counts = counts
            .split('x')
            .map(|n| match n.trim().parse::<usize>() {
                Ok(v) if v > 0 => Ok(v),
                _ => Err(bad(
                    token,
                    format!("grid count {n:?} is not a positive integer"),
                )),
            })
            .collect::<Result<Vec<_>>>()?;
        let (mut width, mut lo, mut hi) = (None, None, None);
        for opt in opts {
            let dup = || bad(token, format!("option {opt:?} given twice"));
            match opt.split_once('=') {
                Some(("width", v)) => {
                    let w = parse_num(token, v)?;
                    if w <= 0.0 {
                        return Err(bad(token, format!("width {w} must be > 0")));
                    }
                    if width.replace(w).is_some() {
                        return Err(dup());
                    }
                }
                Some(("lo", v)) => {
                    if lo.replace(parse_point(token, v)?).is_some() {
                        return Err(dup());
                    }
                }
                Some(("hi", v)) => {
                    if hi.replace(parse_point(token, v)?).is_some() {
                        return Err(dup());
                    }
                }
                _ => {
                    return Err(bad(
                        token,
                        format!("unknown option {opt:?} (expected width=, lo= or hi=)"),
                    ));
                }
            }
        }
        Ok(SpecItem::RbfGrid {
            counts,
            width,
            lo,
            hi,
        })
    }

    /// Append this item's features for the controlled dimensions `dims`.
    fn push_features(&self, dims: &[usize], out: &mut Vec<FeatureRef>) -> Result<()> {
        let token = self.to_string();
        let need_len = |p: &[f64], what: &str| {
            if p.len() == dims.len() {
                Ok(())
            } else {
                Err(bad(
                    &token,
                    format!(
                        "{what} has {} coordinates, but there are {} controlled dimensions",
                        p.len(),
                        dims.len()
                    ),
                ))
            }
        };
        match self {
            SpecItem::Poly { degree } => out.extend(features::polynomial(dims, *degree)),
            SpecItem::Distance { point } => {
                need_len(point, "the point")?;
                out.push(
                    Distance::new(dims.iter().copied(), Anchor::Fixed(point.clone())).into_ref(),
                );
            }
            SpecItem::Bump { point, a } => {
                need_len(point, "the point")?;
                out.push(
                    Bump::new(dims.iter().copied(), Anchor::Fixed(point.clone()), *a).into_ref(),
                );
            }
            SpecItem::RbfGrid {
                counts,
                width,
                lo,
                hi,
            } => {
                let k = dims.len();
                if counts.len() != k {
                    return Err(bad(
                        &token,
                        format!(
                            "{} grid counts, but there are {k} controlled dimensions",
                            counts.len()
                        ),
                    ));
                }
                let corner = |c: &Option<Vec<f64>>, default: f64, what: &str| -> Result<Vec<f64>> {
                    match c {
                        None => Ok(vec![default; k]),
                        Some(v) if v.len() == 1 => Ok(vec![v[0]; k]),
                        Some(v) => need_len(v, what).map(|()| v.clone()),
                    }
                };
                let lo = corner(lo, 0.0, "lo")?;
                let hi = corner(hi, 1.0, "hi")?;
                let width = width.unwrap_or_else(|| {
                    let span = hi[0] - lo[0];
                    if counts[0] > 1 {
                        span / (counts[0] - 1) as f64
                    } else {
                        span
                    }
                });
                let grid = features::gaussian_grid(dims, counts, &lo, &hi, width)
                    .map_err(|e| bad(&token, e))?;
                out.extend(grid);
            }
            SpecItem::Products { squares } => {
                if out.is_empty() {
                    return Err(bad(&token, "no features before it to multiply"));
                }
                let products = features::pairwise_products(out, *squares);
                out.extend(products);
            }
        }
        Ok(())
    }
}

impl fmt::Display for SpecItem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SpecItem::Poly { degree } => write!(f, "poly:{degree}"),
            SpecItem::Distance { point } => write!(f, "distance:{}", fmt_point(point)),
            SpecItem::Bump { point, a } => write!(f, "bump:{}:a={a}", fmt_point(point)),
            SpecItem::RbfGrid {
                counts,
                width,
                lo,
                hi,
            } => {
                let counts: Vec<String> = counts.iter().map(usize::to_string).collect();
                write!(f, "rbf-grid:{}", counts.join("x"))?;
                if let Some(w) = width {
                    write!(f, ":width={w}")?;
                }
                if let Some(lo) = lo {
                    write!(f, ":lo={}", fmt_point(lo))?;
                }
                if let Some(hi) = hi {
                    write!(f, ":hi={}", fmt_point(hi))?;
                }
                Ok(())
            }
            SpecItem::Products { squares } => {
                if *squares {
                    write!(f, "products:squares")
                } else {
                    write!(f, "products")
                }
            }
        }
    }
}

impl FeatureSpec {
    /// Parse a specification (grammar in the module documentation).
    /// An empty specification or item is an error.
    pub fn parse(spec: &str) -> Result<Self> {
        if spec.trim().is_empty() {
            return Err(DpmmError::Config("feature spec is empty".into()));
        }
        let items = spec
            .split(',')
            .map(SpecItem::parse)
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { items })
    }

    /// A specification from items.
    #[must_use]
    pub fn from_items(items: Vec<SpecItem>) -> Self {
        Self { items }
    }

    /// The items, in order.
    #[must_use]
    pub fn items(&self) -> &[SpecItem] {
        &self.items
    }

    /// The features for the controlled dimensions `dims`, in order.
    pub fn features(&self, dims: &[usize]) -> Result<Vec<FeatureRef>> {
        let mut out = Vec::new();
        for item in &self.items {
            item.push_features(dims, &mut out)?;
        }
        Ok(out)
    }

    /// The potential field over a `dim`-dimensional state, all dimensions controlled.
    pub fn build(&self, dim: usize) -> Result<PotentialField> {
        let dims: Vec<usize> = (0..dim).collect();
        self.build_with(dim, &dims)
    }

    /// The potential field over a `dim`-dimensional state whose controlled
    /// dimensions (the `p` of every item) are `controlled`.
    pub fn build_with(&self, dim: usize, controlled: &[usize]) -> Result<PotentialField> {
        PotentialField::builder(dim)
            .controlled(controlled.iter().copied())
            .features(self.features(controlled)?)
            .build()
    }
}

impl fmt::Display for FeatureSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, item) in self.items.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{item}")?;
        }
        Ok(())
    }
}

impl std::str::FromStr for FeatureSpec {
    type Err = DpmmError;
    fn from_str(s: &str) -> Result<Self> {
        Self::parse(s)
    }
}
