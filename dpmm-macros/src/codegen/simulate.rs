//! Codegen of forward simulation: `sample_prior`, `sample_data`, label-invariant
//! test functions and the `GenerativeModel` impl, so Geweke's joint-distribution
//! test (`dpmm::testing::geweke::Generated`) runs on every generated model.

use super::det;
use crate::ir::*;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// Inherent methods and the `GenerativeModel` impl for `spec`.
pub fn expand(spec: &Spec, p: &TokenStream) -> TokenStream {
    let name = &spec.name;
    let state = format_ident!("{}State", name);
    let me = quote!(self);
    let beta = &spec.coef.name;
    let beta_s = beta.to_string();
    let sig = &spec.noise.name;
    let sig_s = sig.to_string();
    let pc = spec.noise.per_cluster;
    let sim = quote!(#p::dsl::simulate);
    let dist = quote!(#p::dpmm_core::dist);

    // Noise prior law (an error for Jeffreys).
    let (improper_noise, noise_law) = match &spec.noise.prior {
        NoisePrior::Jeffreys => (
            quote! {
                return ::std::result::Result::Err(#sim::improper(#sig_s, "the Jeffreys prior 1/sigma2"));
            },
            quote!(#dist::InvGamma::new(1.0, 1.0)?),
        ),
        NoisePrior::InvGamma(a, b) => {
            let (a, b) = (det(spec, a, &me), det(spec, b, &me));
            (
                quote!(),
                quote!(#sim::prior_of(#sig_s, #dist::InvGamma::new(#a, #b))?),
            )
        }
    };
    let lam_draw = match &spec.rate {
        Some(r) => {
            let (a, b) = (det(spec, &r.shape, &me), det(spec, &r.rate, &me));
            let ls = r.name.to_string();
            quote!(#sim::positive_draw(&#sim::prior_of(#ls, #dist::Gamma::new(#a, #b))?, rng))
        }
        None => quote!(0.0),
    };
    let tau = spec.scales.as_ref().map(|s| s.name.clone());
    let gscale = spec.coef.gscale.as_ref();
    let tau_ref = |c: &TokenStream| match (&tau, gscale) {
        (Some(t), _) => quote!(&#c.#t),
        (None, None) if !spec.factors.is_empty() => quote!(&#c.__vvec),
        (None, None) if spec.coef.spike.is_some() => quote!(&#c.__vvec),
        (None, Some(_)) => quote!(&#c.__vvec),
        (None, None) => quote!(&self.__empty),
    };
    let flat_check = tau.as_ref().map(|t| {
        let ts = t.to_string();
        quote! {
            if self.__flat_any() {
                return ::std::result::Result::Err(#sim::improper(#ts, "a zero Exponential rate (lambda = 0: a flat prior on the coefficients)"));
            }
        }
    });
    let draw_params = |c: &TokenStream, s2: &TokenStream| {
        let tau_draw = tau.as_ref().map(|t| {
            let ts = t.to_string();
            quote! {
                for __j in 0..self.__p {
                    let law = #sim::prior_of(#ts, #dist::Exponential::new(self.__rate(lambda2, __j)))?;
                    #c.#t[__j] = #sim::positive_draw(&law, rng);
                }
            }
        });
        let tr = tau_ref(c);
        quote! {
            #tau_draw
            for __j in 0..self.__p {
                let v = self.__var(#s2, #tr, __j);
                #c.#beta[__j] = #p::dpmm_core::dist::Dist::draw(&#sim::prior_of(#beta_s, #dist::Normal::new(0.0, v))?, rng);
            }
        }
    };

    let tests_common_names = |names: &mut Vec<String>| {
        if let Some(r) = &spec.rate {
            names.push(format!("ln {}", r.name));
        }
        if let Some(t) = &tau {
            names.push(format!("mean ln {t}"));
        }
        names.push(format!("mean ln |{beta}|^2"));
        names.push(format!("RSS / (n {sig})"));
    };

    let (sample_prior_body, sample_data_body, refresh_body, names, values) = match &spec.mixture {
        None => {
            let s2 = quote!(state.#sig);
            let c = quote!(state);
            let params = draw_params(&c, &s2);
            let lam_set = spec.rate.as_ref().map(|r| {
                let l = &r.name;
                quote!(state.#l = lambda2;)
            });
            let g_draw = gscale.map(|g| {
                let v = &g.name;
                let vs = v.to_string();
                match &g.prior {
                    NoisePrior::Jeffreys => quote! {
                        let _ = &mut state;
                        if self.__p > 0 {
                            return ::std::result::Result::Err(#sim::improper(#vs, "the Jeffreys prior 1/v"));
                        }
                    },
                    NoisePrior::InvGamma(..) => quote! {
                        state.#v = #sim::positive_draw(&self.__gscale_prior()?, rng);
                        state.__vvec.fill(state.#v);
                    },
                }
            });
            let f_draw = super::factors::prior_draw(spec, p);
            let s_draw = spec.coef.spike.as_ref().map(|sp| {
                let (g, pi) = (&sp.g, &sp.pi);
                quote! {
                    state.#pi = #p::dpmm_core::dist::Dist::draw(&self.__pi_prior()?, rng);
                    let __incl = #p::dpmm_core::dist::Bernoulli::new(state.#pi)?;
                    for __j in 0..self.__p {
                        state.#g[__j] = #p::dpmm_core::dist::Dist::draw(&__incl, rng);
                    }
                    self.__spike_refresh(&mut state);
                }
            });
            let prior = quote! {
                #flat_check
                let lambda2 = #lam_draw;
                let __s2 = #sim::positive_draw(&#noise_law, rng);
                let mut state = self.__state(__s2, lambda2);
                #lam_set
                #g_draw
                #f_draw
                #s_draw
                #params
                ::std::result::Result::Ok(state)
            };
            let data = quote! {
                #sim::redraw_responses(&self.__data, |_| (&state.#beta, state.#sig), rng)
            };
            let mut names = vec![format!("ln {sig}"), format!("(ln {sig})^2")];
            if let Some(g) = gscale {
                names.push(format!("ln {}", g.name));
            }
            let (f_names, f_v) = super::factors::tests(spec);
            names.extend(f_names);
            if let Some(sp) = &spec.coef.spike {
                names.push(sp.pi.to_string());
                names.push(format!("mean {}", sp.g));
            }
            tests_common_names(&mut names);
            let lam_v = spec.rate.as_ref().map(|r| {
                let l = &r.name;
                quote!(v.push(state.#l.ln());)
            });
            let tau_v = tau.as_ref().map(|t| {
                quote!(v.push(state.#t.iter().map(|x| x.ln()).sum::<f64>() / self.__p.max(1) as f64);)
            });
            let s_v = spec.coef.spike.as_ref().map(|sp| {
                let (g, pi) = (&sp.g, &sp.pi);
                quote! {
                    v.push(state.#pi);
                    v.push(state.#g.iter().filter(|x| **x).count() as f64 / state.#g.len().max(1) as f64);
                }
            });
            let g_v = gscale.map(|g| {
                let n = &g.name;
                quote!(v.push(state.#n.ln());)
            });
            let values = quote! {
                let ls = state.#sig.ln();
                let ls2 = ls * ls;
                let mut v = ::std::vec![ls, ls2];
                #g_v
                #f_v
                #s_v
                #lam_v
                #tau_v
                v.push(state.#beta.norm_squared().ln());
                let (mut rss, mut n) = (0.0, 0usize);
                for s in data.stats() { rss += s.rss(&state.#beta); n += s.n; }
                v.push(rss / (n.max(1) as f64 * state.#sig));
                v
            };
            let refresh = match gscale {
                Some(g) => {
                    let v = &g.name;
                    quote!(state.__vvec.fill(state.#v);)
                }
                None if !spec.factors.is_empty() => quote!(self.__factor_refresh(state)?;),
                None if spec.coef.spike.is_some() => quote!(self.__spike_refresh(state);),
                None => quote!(let _ = state;),
            };
            (prior, data, refresh, names, values)
        }
        Some(m) => {
            let labels = &m.labels;
            let (alpha_draw, alpha_name) = match &m.alpha {
                Alpha::Fixed(e) => (det(spec, e, &me), None),
                Alpha::Gamma { name, shape, rate } => {
                    let (a, b) = (det(spec, shape, &me), det(spec, rate, &me));
                    let an = name.to_string();
                    (
                        quote!(#sim::positive_draw(&#sim::prior_of(#an, #dist::Gamma::new(#a, #b))?, rng)),
                        Some(name.clone()),
                    )
                }
            };
            let c = quote!(cl);
            let (s2_global, s2_cluster) = if pc {
                (
                    quote!(1.0),
                    quote! {
                        cl.#sig = #sim::positive_draw(&#noise_law, rng);
                        let sigma2 = cl.#sig;
                    },
                )
            } else {
                (
                    quote!(#sim::positive_draw(&#noise_law, rng)),
                    quote!(let sigma2 = __s2;),
                )
            };
            let params = draw_params(&c, &quote!(sigma2));
            let mean = spec.coef.mean.as_ref();
            let mu_draw = mean.map(|m| {
                let mu = &m.name;
                quote! {
                    for __j in 0..self.__p {
                        state.#mu[__j] = #p::dpmm_core::dist::Dist::draw(&self.__mu_prior(__j)?, rng);
                    }
                }
            });
            let mu_shift = mean.map(|m| {
                let mu = &m.name;
                quote! {
                    cl.__b.copy_from(&cl.#beta);
                    cl.#beta += &state.#mu;
                }
            });
            let mu_reshift = mean.map(|_| quote!(self.__reshift(&mut state)?;));
            let spike = spec.coef.spike.as_ref();
            let pi_draw = spike.map(|sp| {
                let pi = &sp.pi;
                quote! {
                    state.#pi = #p::dpmm_core::dist::Dist::draw(&self.__pi_prior()?, rng);
                    let __incl = #p::dpmm_core::dist::Bernoulli::new(state.#pi)?;
                }
            });
            let g_cluster_draw = spike.map(|sp| {
                let g = &sp.g;
                quote! {
                    for __j in 0..self.__p {
                        cl.#g[__j] = #p::dpmm_core::dist::Dist::draw(&__incl, rng);
                    }
                    self.__spike_factors(cl);
                }
            });
            let fac_draw = spec.noise.factor.as_ref().map(|f| {
                let v = &f.name;
                quote!(cl.#v = #sim::positive_draw(&self.__factor_prior()?, rng);)
            });
            let slice_draws: Vec<TokenStream> = spec
                .slices
                .iter()
                .map(|sl| {
                    let n = &sl.name;
                    let f = format_ident!("__prior_{}", n);
                    if sl.family == "Normal" {
                        quote!(state.#n = #p::dpmm_core::dist::Dist::draw(&self.#f()?, rng);)
                    } else {
                        quote!(state.#n = #sim::positive_draw(&self.#f()?, rng);)
                    }
                })
                .collect();
            let slice_vals: Vec<TokenStream> = spec
                .slices
                .iter()
                .map(|sl| {
                    let n = &sl.name;
                    quote!(state.#n)
                })
                .collect();
            let w_draw = spec.weights.as_ref().map(|w| {
                let wn = &w.name;
                quote! {
                    let __wlaw = self.__w_prior(#(#slice_vals),*)?;
                    for __wi in state.#wn.iter_mut() {
                        *__wi = #sim::positive_draw(&__wlaw, rng);
                    }
                    self.__reweight(&mut state)?;
                }
            });
            let prior = quote! {
                #flat_check
                let __alpha: f64 = #alpha_draw;
                let lambda2 = #lam_draw;
                let __s2 = #s2_global;
                let __labels = #sim::crp_labels(self.__data.len(), __alpha, rng);
                let mut state = self.__state(&#p::Init::Labels(__labels), __s2, lambda2, __alpha)?;
                #mu_draw
                #pi_draw
                for cl in state.#labels.clusters_mut() {
                    #s2_cluster
                    #fac_draw
                    #g_cluster_draw
                    #params
                    #mu_shift
                }
                #mu_reshift
                #(#slice_draws)*
                #w_draw
                ::std::result::Result::Ok(state)
            };
            let sig_at = match (&spec.noise.factor, pc) {
                (Some(f), _) => {
                    let v = &f.name;
                    quote!(state.#sig * cl.#v)
                }
                (None, true) => quote!(cl.#sig),
                (None, false) => quote!(state.#sig),
            };
            let w_div = spec.weights.as_ref().map(|w| {
                let wn = &w.name;
                quote!(/ state.#wn[i])
            });
            let data = quote! {
                let part = &state.#labels;
                #sim::redraw_responses(&self.__data, |i| {
                    let cl = &part.clusters()[part.labels()[i]];
                    (&cl.#beta, #sig_at #w_div)
                }, rng)
            };
            let mut names = vec![
                "K".to_string(),
                "K^2".to_string(),
                "pairs together".to_string(),
            ];
            if pc {
                names.push(format!("mean ln {sig}[c_i]"));
                names.push(format!("(mean ln {sig}[c_i])^2"));
            } else {
                names.push(format!("ln {sig}"));
                names.push(format!("(ln {sig})^2"));
            }
            if let Some(f) = &spec.noise.factor {
                names.push(format!("mean ln {}[c_i]", f.name));
            }
            if let Some(m) = &spec.coef.mean {
                names.push(format!("mean {}", m.name));
                names.push(format!("mean {}^2", m.name));
            }
            if let Some(sp) = &spec.coef.spike {
                names.push(sp.pi.to_string());
                names.push(format!("mean {}[c_i]", sp.g));
            }
            if let Some(a) = &alpha_name {
                names.push(format!("ln {a}"));
            }
            if let Some(w) = &spec.weights {
                names.push(format!("mean ln {}", w.name));
                names.push(format!("(mean ln {})^2", w.name));
            }
            for sl in &spec.slices {
                names.push(if sl.family == "Normal" {
                    sl.name.to_string()
                } else {
                    format!("ln {}", sl.name)
                });
            }
            tests_common_names(&mut names);
            if let (Some(w), Some(last)) = (&spec.weights, names.last_mut()) {
                *last = format!("RSS {} / (n {sig})", w.name);
            }
            if let (Some(f), Some(last)) = (&spec.noise.factor, names.last_mut()) {
                *last = format!("RSS / (n {sig} {}[c_i])", f.name);
            }
            let lam_v = spec.rate.as_ref().map(|r| {
                let l = &r.name;
                quote!(v.push(state.#l.ln());)
            });
            // with weights the residual is scaled by them (a Student-t
            // residual's square has no finite mean for nu <= 2)
            let w_mul = spec.weights.as_ref().map(|w| {
                let wn = &w.name;
                quote!(* state.#wn.get(i).copied().unwrap_or(1.0))
            });
            let alpha_v = alpha_name.as_ref().map(|a| quote!(v.push(state.#a.ln());));
            let spike_v = spec.coef.spike.as_ref().map(|sp| {
                let (g, pi) = (&sp.g, &sp.pi);
                quote! {
                    v.push(state.#pi);
                    let mut __gin = 0.0;
                    for &c in labels {
                        let gc = &part.clusters()[c].#g;
                        __gin += gc.iter().filter(|x| **x).count() as f64 / gc.len().max(1) as f64;
                    }
                    v.push(__gin / m);
                }
            });
            let mu_v = spec.coef.mean.as_ref().map(|m| {
                let mu = &m.name;
                quote! {
                    let __pp = state.#mu.len().max(1) as f64;
                    v.push(state.#mu.sum() / __pp);
                    v.push(state.#mu.norm_squared() / __pp);
                }
            });
            let (fac_decl, fac_acc, fac_v) = match &spec.noise.factor {
                Some(f) => {
                    let vn = &f.name;
                    (
                        quote!(let mut ln_fac = 0.0;),
                        quote!(ln_fac += cl.#vn.ln();),
                        quote!(v.push(ln_fac / m);),
                    )
                }
                None => (quote!(), quote!(), quote!()),
            };
            let w_v = spec.weights.as_ref().map(|w| {
                let wn = &w.name;
                quote! {
                    let __lw = state.#wn.iter().map(|x| x.ln()).sum::<f64>() / state.#wn.len().max(1) as f64;
                    v.push(__lw);
                    v.push(__lw * __lw);
                }
            });
            let slice_v: Vec<TokenStream> = spec
                .slices
                .iter()
                .map(|sl| {
                    let n = &sl.name;
                    if sl.family == "Normal" {
                        quote!(v.push(state.#n);)
                    } else {
                        quote!(v.push(state.#n.ln());)
                    }
                })
                .collect();
            let (tau_acc, tau_v) = match &tau {
                Some(t) => (
                    quote!(ln_tau += cl.#t.iter().map(|x| x.ln()).sum::<f64>() / self.__p.max(1) as f64;),
                    quote!(v.push(ln_tau / m);),
                ),
                None => (quote!(), quote!()),
            };
            let values = quote! {
                let part = &state.#labels;
                let labels = part.labels();
                let m = labels.len().max(1) as f64;
                let k = part.k() as f64;
                let mut together = 0usize;
                for i in 0..labels.len() {
                    for j in (i + 1)..labels.len() {
                        if labels[i] == labels[j] { together += 1; }
                    }
                }
                let pairs = (labels.len() * labels.len().saturating_sub(1) / 2).max(1) as f64;
                let (mut ln_s2, mut ln_tau, mut ln_b, mut rss) = (0.0, 0.0, 0.0, 0.0);
                #fac_decl
                for (i, &c) in labels.iter().enumerate() {
                    let cl = &part.clusters()[c];
                    let s2: f64 = #sig_at;
                    ln_s2 += s2.ln();
                    #fac_acc
                    #tau_acc
                    ln_b += cl.#beta.norm_squared().ln();
                    if let ::std::option::Option::Some(s) = data.stats().get(i) {
                        rss += s.rss(&cl.#beta) #w_mul / (s.n.max(1) as f64 * s2);
                    }
                }
                let _ = ln_tau;
                let ls = ln_s2 / m;
                let (k2, ls2) = (k * k, ls * ls);
                let mut v = ::std::vec![k, k2, together as f64 / pairs, ls, ls2];
                #fac_v
                #mu_v
                #spike_v
                #alpha_v
                #w_v
                #(#slice_v)*
                #lam_v
                #tau_v
                v.push(ln_b / m);
                v.push(rss / m);
                v
            };
            (
                prior,
                data,
                if spec.weights.is_some() {
                    quote!(self.__reweight(state)?;)
                } else if spec.coef.mean.is_some() {
                    quote!(self.__reshift(state)?;)
                } else if spec.coef.spike.is_some() {
                    quote! {
                        self.__spike_refresh(state);
                        state.#labels.refresh_stats(self.__data.stats())?;
                    }
                } else {
                    quote!(state.#labels.refresh_stats(self.__data.stats())?;)
                },
                names,
                values,
            )
        }
    };
    let sample_prior_body = if improper_noise.is_empty() {
        sample_prior_body
    } else {
        quote! {
            let _ = rng;
            #improper_noise
        }
    };
    let prior_doc = "Draw a state from the prior: every parameter from its prior, the partition (for a mixture) from the Chinese restaurant process. Errors when a prior is improper (a Jeffreys noise variance, a zero Exponential rate), naming the variable.";
    quote! {
        impl #name {
            #[doc = #prior_doc]
            pub fn sample_prior<R: #p::rand::Rng + ?Sized>(&self, rng: &mut R) -> #p::Result<#state> {
                #sample_prior_body
            }
            /// Draw new responses from the likelihood given `state`, at this
            /// sampler's designs (names and designs kept; `Y_i ~ N(X_i beta, sigma2 I)`).
            pub fn sample_data<R: #p::rand::Rng + ?Sized>(&self, state: &#state, rng: &mut R) -> #p::Result<#p::Dataset> {
                #sample_data_body
            }
        }

        impl #p::GenerativeModel for #name {
            fn sample_prior<R: #p::rand::Rng + ?Sized>(&self, rng: &mut R) -> #p::Result<#state> {
                #name::sample_prior(self, rng)
            }
            fn sample_data<R: #p::rand::Rng + ?Sized>(&self, state: &#state, rng: &mut R) -> #p::Result<#p::Dataset> {
                #name::sample_data(self, state, rng)
            }
            fn with_data(&self, data: &#p::Dataset) -> #p::Result<Self> {
                #name::with_data(self, data)
            }
            fn refresh(&self, state: &mut #state) -> #p::Result<()> {
                #refresh_body
                ::std::result::Result::Ok(())
            }
            fn test_names(&self) -> ::std::vec::Vec<::std::string::String> {
                ::std::vec![#(::std::string::String::from(#names)),*]
            }
            fn test_functions(&self, state: &#state, data: &#p::Dataset) -> ::std::vec::Vec<f64> {
                #values
            }
        }
    }
}
