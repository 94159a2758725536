//! Codegen of a DP mixture: the cluster struct, its `LinearGaussianPrior`
//! impl for the shared assignment kernel (`dpmm::sparse::assignment_sweep`),
//! the state, updates, conditionals and `Model` impl.

use super::{Parts, det, pf_move_tokens};
use crate::ir::*;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

pub(super) struct MixNames<'a> {
    pub name: &'a syn::Ident,
    pub state: &'a syn::Ident,
    pub cluster: &'a syn::Ident,
    pub kernel: &'a syn::Ident,
    pub beta: &'a syn::Ident,
    pub sig: &'a syn::Ident,
    pub tau: Option<&'a syn::Ident>,
    pub lam: Option<&'a syn::Ident>,
}

#[allow(clippy::too_many_arguments)]
pub(super) fn mixture_body(
    spec: &Spec,
    m: &Mixture,
    p: &TokenStream,
    n: &MixNames,
    quad_term: &dyn Fn(&TokenStream, &TokenStream, &TokenStream) -> TokenStream,
    n_coef: &TokenStream,
    tau_of: &dyn Fn(&TokenStream) -> TokenStream,
    lam_of: &dyn Fn(&TokenStream) -> TokenStream,
    sig_of: &dyn Fn(&TokenStream, &TokenStream) -> TokenStream,
) -> Parts {
    let MixNames {
        name,
        state,
        cluster,
        kernel,
        beta,
        sig,
        tau,
        lam,
        ..
    } = *n;
    let pf_move = pf_move_tokens(spec);
    let labels = &m.labels;
    let sig_s = sig.to_string();
    let pc = spec.noise.per_cluster;
    let me = quote!(self);
    let km = quote!(self.m);
    let has_w = spec.weights.is_some();
    // with a shared mean `mu`, clusters keep their deviation `__b = beta -
    // mu` for the engine and every update runs on the residual statistics
    // (`dsl::means`); without one, `bi` is `beta` and nothing changes
    let mean = spec.coef.mean.as_ref();
    let bi = if mean.is_some() {
        format_ident!("__b")
    } else {
        beta.clone()
    };
    let fp = factor_parts(spec, p, state, labels, &bi);
    let FactorParts {
        field: fp_field,
        init: fp_init,
        kernel_mul: fp_kmul,
        kernel_div: fp_kdiv,
        base_draw: fp_base,
        rss_div: fp_rss_div,
        lik_mul: fp_lik_mul,
        ln_prior: fp_ln_prior,
        methods: fp_methods,
        sweep_call: fp_sweep,
        ..
    } = &fp;
    // the coefficient draw and law: the shared helpers, or with the
    // cluster's noise `sigma2 * v` apart from the prior's `sigma2`
    let (fp_draw, fp_law, fp_noise, fp_noise_cl) = match &spec.noise.factor {
        Some(f) => {
            let v = &f.name;
            let cs = sig_of(&quote!(state), &quote!(cl));
            (
                format_ident!("__draw_beta_factor"),
                format_ident!("__beta_law_factor"),
                Some(quote!(sigma2 * cl.#v,)),
                Some(quote!(#cs * cl.#v,)),
            )
        }
        None => (
            format_ident!("__draw_beta"),
            format_ident!("__beta_law"),
            None,
            None,
        ),
    };
    let mut wp = super::weights::parts(
        spec,
        p,
        state,
        labels,
        &if pc { quote!(cl.#sig) } else { quote!(__gs) },
        &if pc { quote!(0.0) } else { quote!(state.#sig) },
    );
    let ms = super::spike::mixture_parts(
        spec,
        p,
        state,
        labels,
        cluster,
        &sig_of(&quote!(state), &quote!(cl)),
        &mut wp,
    );
    let super::spike::MixtureSpike {
        field: ms_field,
        init: ms_init,
        kernel_field: ms_kfield,
        kernel_init: ms_kinit,
        base_draw: ms_base,
        ln_cluster: ms_ln,
    } = &ms;
    // what the assignment engine and the cluster statistics see: the
    // trajectories' statistics, scaled by their weights when there are any
    let items = if has_w {
        quote!(&state.__wstats)
    } else if mean.is_some() {
        quote!(&state.__mstats)
    } else {
        quote!(self.__data.stats())
    };
    let shared = if has_w {
        quote!(&state.__wshared)
    } else if mean.is_some() {
        quote!(&state.__mshared)
    } else {
        quote!(&self.__shared)
    };
    let MeanParts {
        field: mean_field,
        init: mean_init,
        state_fields: mean_state_fields,
        state_init: mean_state_init,
        sync: mean_sync,
        shift_law: mean_shift_law,
        methods: mean_methods,
        sweep_call: mean_sweep,
        ln_prior: mean_ln_prior,
    } = mean_parts(
        spec,
        p,
        state,
        labels,
        beta,
        &sig_of(&quote!(state), &quote!(cl)),
        &tau_of(&quote!(cl)),
    );
    // --- cluster struct ---
    let cluster_doc = format!("Parameters of one cluster of a [`{name}`].");
    let beta_doc = format!("Coefficients `{beta}`.");
    let tau_field = tau.map(|t| {
        let d = format!("Scales `{t}[j]`.");
        quote!(#[doc = #d] pub #t: #p::nalgebra::DVector<f64>,)
    });
    let csig_field = pc.then(|| {
        let d = format!("Noise variance `{sig}` of this cluster.");
        quote!(#[doc = #d] pub #sig: f64,)
    });
    let gsig_field = (!pc).then(|| {
        let d = format!("Noise variance `{sig}` (shared).");
        quote!(#[doc = #d] pub #sig: f64,)
    });
    let lam_field = lam.map(|l| {
        let d = format!("Rate `{l}`.");
        quote!(#[doc = #d] pub #l: f64,)
    });
    let (
        alpha_field,
        alpha_val,
        alpha_init,
        alpha_update,
        alpha_ln_prior,
        alpha_scalar,
        alpha_name,
        alpha_call,
    ) = match &m.alpha {
        Alpha::Fixed(e) => {
            let v = det(spec, e, &me);
            (
                quote!(),
                v.clone(),
                quote!(),
                quote!(),
                quote!(0.0),
                quote!(),
                quote!(),
                quote!(),
            )
        }
        Alpha::Gamma {
            name: an,
            shape,
            rate,
        } => {
            let (a, b) = (det(spec, shape, &me), det(spec, rate, &me));
            let d = format!("DP concentration `{an}`.");
            let upd = format_ident!("update_{}", an);
            let cond_alpha = format_ident!("conditional_{}", an);
            let ans = an.to_string();
            (
                quote!(#[doc = #d] pub #an: f64,),
                quote!(state.#an),
                quote!(#an: __alpha,),
                quote! {
                    /// The prior of the concentration, a registry type.
                    fn __alpha_prior(&self) -> #p::Result<#p::dpmm_core::dist::Gamma> {
                        #p::dsl::simulate::prior_of(#ans, #p::dpmm_core::dist::Gamma::new(#a, #b))
                    }
                    /// The Escobar & West (1995) transition of the concentration
                    /// from its current value (MATH.md section 4; registry rule
                    /// `Gamma x CrpPartition`).
                    pub fn #cond_alpha(&self, state: &#state) -> #p::Result<#p::dpmm_core::conjugate::EscobarWest> {
                        let stats = #p::dpmm_core::conjugate::CrpStats { k: state.#labels.k(), m: state.#labels.m(), alpha: state.#an };
                        <#p::dpmm_core::dist::Gamma as #p::dpmm_core::conjugate::Conjugate<#p::dpmm_core::conjugate::CrpPartition>>::posterior(&self.__alpha_prior()?, &stats)
                    }
                    /// Escobar & West (1995) update of the concentration (MATH.md section 4).
                    pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                        let law = self.#cond_alpha(state)?;
                        state.#an = #p::dsl::draw::positive(#ans, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                        ::std::result::Result::Ok(())
                    }
                },
                quote!(self.__alpha_prior().map_or(f64::NEG_INFINITY, |d| #p::dpmm_core::dist::Dist::ln_pdf(&d, &state.#an))),
                quote!(state.#an,),
                quote!(::std::string::String::from(#ans),),
                quote!(self.#upd(state, rng)?;),
            )
        }
    };
    let alpha_start = match &m.alpha {
        Alpha::Fixed(_) => quote!(0.0),
        Alpha::Gamma { shape, rate, .. } => {
            let (a, b) = (det(spec, shape, &me), det(spec, rate, &me));
            quote!((#a / #b))
        }
    };
    let wp_state_fields = &wp.state_fields;
    let labels_doc = format!("The DP partition `{labels}` with each cluster's parameters.");
    let state_fields = quote! {
        #[doc = #labels_doc] pub #labels: #p::dsl::Partition<#cluster>,
        #gsig_field
        #lam_field
        #alpha_field
        __scratch: #p::dpmm_core::sparse::SweepScratch<#cluster>,
        __stats_cache: #p::dpmm_core::dp::partition::StatsCache,
        __wq: #p::dsl::LinearWorkspace,
        __wqs: ::std::vec::Vec<#p::dsl::LinearWorkspace>,
        __lnq0: ::std::vec::Vec<f64>,
        #wp_state_fields
        #mean_state_fields
    };
    // --- kernel ---
    let c = quote!(c);
    let ksig = if pc {
        quote!(c.#sig)
    } else {
        quote!(self.sigma2)
    };
    let ktau = match tau {
        Some(t) => quote!(&c.#t),
        None if ms_field.is_some() => quote!(&c.__vvec),
        None => quote!(&self.m.__empty),
    };
    let tau_draw = tau.map(|t| {
        let ts = t.to_string();
        quote! {
            for __j in 0..self.m.__p {
                c.#t[__j] = if self.m.__is_flat(__j) {
                    f64::INFINITY
                } else {
                    let law = #p::dsl::simulate::prior_of(#ts, #p::dpmm_core::dist::Exponential::new(self.m.__rate(self.lambda2, __j)))?;
                    #p::dsl::simulate::positive_draw(&law, rng)
                };
            }
        }
    });
    let sig_draw = if pc {
        quote!(c.#sig = #p::dsl::simulate::positive_draw(&self.m.__noise_prior()?, rng);)
    } else {
        quote!()
    };
    let _ = &km;
    let extra_items = quote! {
        #[doc = #cluster_doc]
        #[derive(Debug, Clone)]
        pub struct #cluster {
            #[doc = #beta_doc] pub #beta: #p::nalgebra::DVector<f64>,
            #tau_field
            #csig_field
            #fp_field
            #mean_field
            #ms_field
        }

        #[doc(hidden)]
        struct #kernel<'a> {
            m: &'a #name,
            sigma2: f64,
            lambda2: f64,
            #ms_kfield
        }

        /// The cluster family as the shared assignment kernel
        /// (`dpmm::sparse::assignment_sweep`) sees it, with this sweep's
        /// hyperparameters.
        impl<'a> #p::dpmm_core::sparse::LinearGaussianPrior for #kernel<'a> {
            type Cluster = #cluster;
            fn n_features(&self) -> usize {
                self.m.__p
            }
            fn beta<'c>(&self, c: &'c #cluster) -> &'c #p::nalgebra::DVector<f64> {
                &c.#bi
            }
            fn beta_mut<'c>(&self, c: &'c mut #cluster) -> &'c mut #p::nalgebra::DVector<f64> {
                &mut c.#bi
            }
            fn noise(&self, c: &#cluster) -> f64 {
                let _ = c;
                #ksig #fp_kmul
            }
            fn scales(&self, c: &#cluster, out: &mut [f64]) {
                let sigma2 = #ksig;
                for (__j, o) in out.iter_mut().enumerate() {
                    *o = if self.m.__is_flat(__j) {
                        f64::INFINITY
                    } else {
                        self.m.__var(sigma2, #ktau, __j) / sigma2 #fp_kdiv
                    };
                }
            }
            fn draw_base<R: #p::rand::Rng + ?Sized>(&self, c: &mut #cluster, rng: &mut R) -> #p::Result<()> {
                let _ = (&c, &rng);
                #tau_draw
                #sig_draw
                #fp_base
                #ms_base
                ::std::result::Result::Ok(())
            }
            fn new_cluster(&self) -> #cluster {
                self.m.__template()
            }
        }
    };
    // --- model fields / new ---
    let is_laplace = matches!(m.scheme, Scheme::Laplace);
    let laplace_field = is_laplace.then(|| quote!(__laplace: ::std::vec::Vec<<#p::dpmm_core::marginal::LaplaceMarginal as #p::dpmm_core::marginal::Marginal>::Cache>,));
    let laplace_init = is_laplace.then(|| quote! {
        let __laplace = data.stats().iter()
            .map(|s| #p::dpmm_core::marginal::Marginal::prepare(&#p::dpmm_core::marginal::LaplaceMarginal, s))
            .collect::<#p::Result<::std::vec::Vec<_>>>()?;
    });
    let laplace_move = is_laplace.then(|| quote!(__laplace,));
    let model_fields = quote! {
        __n_rows: usize,
        __shared: #p::dpmm_core::sparse::LinearShared,
        #laplace_field
    };
    let new_body = quote! {
        let __n_rows = data.total_rows();
        let __shared = #p::dpmm_core::sparse::LinearShared::new(data.stats())?;
        #laplace_init
        let mut __m = Self { settings, __p, __empty: #p::nalgebra::DVector::zeros(0), #(#pf_move)* __n_rows, __shared, #laplace_move __data: data.clone(), __n_flat: 0 };
    };
    // --- methods ---
    let st = quote!(state);
    let gsig = if pc { quote!(0.0) } else { quote!(state.#sig) };
    let lam_val = lam_of(&st);
    let upd_labels = format_ident!("update_{}", labels);
    let sk = quote!(#p::dpmm_core::sparse);
    let sweep_call = match m.scheme {
        Scheme::Auxiliary(m_aux) => quote! {
            #sk::assignment_sweep(&kernel, #shared, #items, state.#labels.dp_mut(),
                #sk::NewClusterRule::ExactAuxiliary { m_aux: #m_aux }, alpha, &mut state.__scratch, rng)
        },
        Scheme::Laplace => quote! {
            let params = #p::dpmm_core::marginal::BaseParams {
                sigma2: kernel.sigma2,
                lambda2: 2.0 * self.__rate(kernel.lambda2, 0) / self.__kappa(1.0, 0),
            };
            if self.__flat_any() {
                state.__lnq0.clear();
                state.__lnq0.resize(self.__laplace.len(), f64::NEG_INFINITY);
            } else {
                #p::dpmm_core::marginal::Marginal::ln_marginals(&#p::dpmm_core::marginal::LaplaceMarginal,
                    self.__data.stats(), &self.__laplace, &params, &mut state.__lnq0)?;
            }
            #sk::assignment_sweep(&kernel, #shared, #items, state.#labels.dp_mut(),
                #sk::NewClusterRule::Collapsed { ln_q0: &state.__lnq0 }, alpha, &mut state.__scratch, rng)
        },
        Scheme::Gaussian => quote! {
            let sigma2 = kernel.sigma2;
            state.__lnq0.clear();
            for s in #items {
                state.__lnq0.push(#p::dsl::linalg::ln_integrated_likelihood(&mut state.__wq, s, sigma2, |__j| self.__var(sigma2, &self.__empty, __j))?);
            }
            #sk::assignment_sweep(&kernel, #shared, #items, state.#labels.dp_mut(),
                #sk::NewClusterRule::Collapsed { ln_q0: &state.__lnq0 }, alpha, &mut state.__scratch, rng)
        },
    };
    let cl = quote!(cl);
    let cl_tau = tau_of(&cl);
    let cl_sig = sig_of(&st, &cl);
    let upd_beta = format_ident!("update_{}", beta);
    let cond_beta = format_ident!("conditional_{}", beta);
    let tau_methods = tau.map(|t| {
        let cond = format_ident!("conditional_{}", t);
        let upd = format_ident!("update_{}", t);
        let ts = t.to_string();
        quote! {
            /// The conditional of scale `j` of cluster `k` given the rest (paper
            /// Eq. 12; registry rule `Exponential x NormalScale`): the law of
            /// `tau2_jk` itself. An error for a flat coordinate (zero rate).
            pub fn #cond(&self, state: &#state, k: usize, j: usize) -> #p::Result<#p::dpmm_core::dist::ReciprocalInverseGaussian> {
                let cl = &state.#labels.clusters()[k];
                self.__tau2_law(cl.#bi[j], #cl_sig, #lam_val, j)
            }
            /// Draw every scale of cluster `k` from its conditional (flat
            /// coordinates stay at +inf).
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, k: usize, rng: &mut R) -> #p::Result<()> {
                for j in 0..self.__p {
                    if self.__is_flat(j) {
                        state.#labels.clusters_mut()[k].#t[j] = f64::INFINITY;
                        continue;
                    }
                    let law = self.#cond(state, k, j)?;
                    let v = #p::dsl::draw::positive(#ts, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                    state.#labels.clusters_mut()[k].#t[j] = v;
                }
                ::std::result::Result::Ok(())
            }
        }
    });
    let cond_sig = format_ident!("conditional_{}", sig);
    let upd_sig = format_ident!("update_{}", sig);
    let quad_cl = quad_term(&quote!(&cl.#bi), &cl_tau, &cl_sig);
    let sig_methods = if pc {
        quote! {
            /// The conditional of cluster `k`'s noise variance (InvGamma; MATH.md
            /// section 4 per cluster; registry rule `InvGamma x NormalVariance`).
            pub fn #cond_sig(&self, state: &#state, k: usize) -> #p::Result<#p::dpmm_core::dist::InvGamma> {
                let cl = &state.#labels.clusters()[k];
                let s = state.#labels.stat(k);
                let ss = s.rss(&cl.#bi) + #quad_cl;
                self.__sigma2_law(s.n, #n_coef, ss)
            }
            /// Draw every cluster's noise variance.
            pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                for k in 0..state.#labels.k() {
                    let law = self.#cond_sig(state, k)?;
                    let v = #p::dsl::draw::positive(#sig_s, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                    state.#labels.clusters_mut()[k].#sig = v;
                }
                ::std::result::Result::Ok(())
            }
        }
    } else {
        quote! {
            /// The conditional of the shared noise variance: `InvGamma(a0 + (N + K p)/2,
            /// b0 + (sum_k RSS_k + sum_k beta_k' D_k^-1 beta_k)/2)` (MATH.md section 4;
            /// registry rule `prior x NormalVariance`).
            pub fn #cond_sig(&self, state: &#state) -> #p::Result<#p::dpmm_core::dist::InvGamma> {
                let mut ss = 0.0;
                let part = &state.#labels;
                for (cl, s) in part.clusters().iter().zip(part.stats()) {
                    ss += s.rss(&cl.#bi) #fp_rss_div + #quad_cl;
                }
                self.__sigma2_law(self.__n_rows, part.k() * #n_coef, ss)
            }
            /// Draw the shared noise variance from its conditional.
            pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                let law = self.#cond_sig(state)?;
                state.#sig = #p::dsl::draw::positive(#sig_s, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                ::std::result::Result::Ok(())
            }
        }
    };
    let lam_methods = lam.map(|l| {
        let cond = format_ident!("conditional_{}", l);
        let upd = format_ident!("update_{}", l);
        let ls = l.to_string();
        quote! {
            /// The conditional of the rate given every cluster's scales (paper
            /// Eq. 14; registry rule `Gamma x ExponentialRate`).
            pub fn #cond(&self, state: &#state) -> #p::Result<#p::dpmm_core::dist::Gamma> {
                let part = &state.#labels;
                let mut sum = 0.0;
                for cl in part.clusters() { sum += self.__rate_sum(#cl_tau); }
                self.__lambda2_law(part.k() * (self.__p - self.__n_flat), sum)
            }
            /// Draw the rate from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                let law = self.#cond(state)?;
                state.#l = #p::dsl::draw::positive(#ls, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                ::std::result::Result::Ok(())
            }
        }
    });
    let tau_init = tau.map(|t| quote!(#t: #p::nalgebra::DVector::from_fn(self.__p, |__j, _| if self.__is_flat(__j) { f64::INFINITY } else { 1.0 }),));
    let csig_init = pc.then(|| quote!(#sig: __s2,));
    let gsig_init = (!pc).then(|| quote!(#sig: __s2,));
    let lam_init = lam.map(|l| quote!(#l: __lam,));
    let lam_start = match &spec.rate {
        Some(r) => {
            let (a, b) = (det(spec, &r.shape, &me), det(spec, &r.rate, &me));
            quote!((#a / #b))
        }
        None => quote!(0.0),
    };
    let cl_sig_par = if pc { quote!(cl.#sig) } else { quote!(__gs) };
    let tau_par = tau.map(|t| {
        let ts = t.to_string();
        quote! {
            for j in 0..self.__p {
                if self.__is_flat(j) {
                    cl.#t[j] = f64::INFINITY;
                    continue;
                }
                let law = self.__tau2_law(cl.#bi[j], #cl_sig_par, __lambda2, j)?;
                cl.#t[j] = #p::dsl::draw::positive(#ts, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
            }
        }
    });
    let wp_state_init = &wp.state_init;
    let wp_methods = &wp.methods;
    let wp_sweep = &wp.sweep_calls;
    let wp_ln_joint = &wp.ln_joint;
    let wp_names = &wp.scalar_names;
    let wp_values = &wp.scalar_values;
    let upd_beta_draw = quote!(self.#fp_draw(&mut state.__wq, &stats[k], #fp_noise sigma2, #cl_tau, rng, &mut cl.#bi));
    let upd_beta_tail = match &mean_sync {
        Some(sync) => quote! {
            let __r = #upd_beta_draw;
            #sync
            __r
        },
        None => upd_beta_draw,
    };
    let methods = quote! {
        #wp_methods
        /// A state with partition `init`, noise variance(s) `__s2`, rate `__lam`,
        /// concentration `__alpha`; coefficients 0, scales 1 (before any update).
        fn __state(&self, init: &#p::Init, __s2: f64, __lam: f64, __alpha: f64) -> #p::Result<#state> {
            let _ = (__s2, __lam, __alpha);
            let template = #cluster { #beta: #p::nalgebra::DVector::zeros(self.__p), #tau_init #csig_init #fp_init #mean_init #ms_init };
            let part = #p::dsl::Partition::new(init, self.__data.stats(), || template.clone())?;
            ::std::result::Result::Ok(#state {
                #labels: part,
                #gsig_init
                #lam_init
                #alpha_init
                __scratch: #p::dpmm_core::sparse::SweepScratch::new(),
                __stats_cache: #p::dpmm_core::dp::partition::StatsCache::new(),
                __wq: #p::dsl::LinearWorkspace::new(self.__p),
                __wqs: ::std::vec::Vec::new(),
                __lnq0: ::std::vec::Vec::with_capacity(self.__data.len()),
                #wp_state_init
                #mean_state_init
            })
        }
        /// A placeholder cluster of the right shape (coefficients 0, scales 1,
        /// noise 1), for the shared kernel's pool.
        fn __template(&self) -> #cluster {
            let __s2 = 1.0;
            let _ = __s2;
            #cluster { #beta: #p::nalgebra::DVector::zeros(self.__p), #tau_init #csig_init #fp_init #mean_init #ms_init }
        }
        /// One sweep over the cluster labels (the sampler plan names the algorithm).
        pub fn #upd_labels<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            let alpha = #alpha_val;
            let kernel = #kernel { m: self, sigma2: #gsig, lambda2: #lam_val #ms_kinit };
            // the kernel needs no cluster statistics: they are set aside and
            // rebuilt once afterwards as item-order sums, reusing those of
            // clusters whose members did not change
            state.#labels.dp_mut().stash_stats(&mut state.__stats_cache);
            let __out = { #sweep_call };
            state.#labels.dp_mut().rebuild_stats_cached(#items, &mut state.__stats_cache)?;
            #mean_sync
            __out
        }
        /// The conditional of cluster `k`'s coefficients given the rest (paper
        /// Eq. 11; registry rule `ScaledDiagNormal x LinearGaussian`).
        pub fn #cond_beta(&self, state: &#state, k: usize) -> #p::Result<#p::dpmm_core::dist::MvNormalPrecision> {
            let cl = &state.#labels.clusters()[k];
            self.#fp_law(state.#labels.stat(k), #fp_noise_cl #cl_sig, #cl_tau) #mean_shift_law
        }
        /// Draw cluster `k`'s coefficients from their Gaussian conditional (paper
        /// Eq. 11), allocation-free in the state's workspace.
        pub fn #upd_beta<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, k: usize, rng: &mut R) -> #p::Result<()> {
            let gs = #gsig;
            let (cls, stats) = state.#labels.clusters_and_stats_mut();
            let cl = &mut cls[k];
            let sigma2 = if #pc { #cl_sig } else { gs };
            let _ = gs;
            #upd_beta_tail
        }
        /// Draw `cl`'s coefficients, then its scales, from their conditionals
        /// (the per-cluster block of a sweep; `__gs` is the shared noise
        /// variance, `__lambda2` the rate).
        fn __update_cluster<R: #p::rand::Rng + ?Sized>(
            &self,
            cl: &mut #cluster,
            s: &#p::SuffStats,
            ws: &mut #p::dsl::LinearWorkspace,
            __gs: f64,
            __lambda2: f64,
            rng: &mut R,
        ) -> #p::Result<()> {
            let _ = (__gs, __lambda2);
            let sigma2 = #cl_sig_par;
            self.#fp_draw(ws, s, #fp_noise sigma2, #cl_tau, rng, &mut cl.#bi)?;
            #tau_par
            ::std::result::Result::Ok(())
        }
        #tau_methods
        #sig_methods
        #fp_methods
        #mean_methods
        #lam_methods
        #alpha_update
    };
    let upd_lam_call = lam.map(|l| {
        let u = format_ident!("update_{}", l);
        quote!(self.#u(state, rng)?;)
    });
    let lam_scalar = lam.map(|l| quote!(state.#l,));
    let lam_name = lam.map(|l| {
        let s = l.to_string();
        quote!(::std::string::String::from(#s),)
    });
    let gsig_scalar = (!pc).then(|| quote!(state.#sig,));
    let gsig_name = (!pc).then(|| quote!(::std::string::String::from(#sig_s),));
    let gsig_prior = if pc {
        quote!(0.0)
    } else {
        quote!(self.__ln_noise_prior(state.#sig))
    };
    let csig_prior = if pc {
        quote!(self.__ln_noise_prior(cl.#sig))
    } else {
        quote!(0.0)
    };
    let trait_items = quote! {
        fn init<R: #p::rand::Rng + ?Sized>(&self, rng: &mut R) -> #p::Result<#state> {
            let (mut yty, mut nr) = (0.0, 0usize);
            for s in self.__data.stats() { yty += s.yty; nr += s.n; }
            let s2 = if nr > 0 && yty > 0.0 { yty / nr as f64 } else { 1.0 };
            let mut state = self.__state(&self.settings.init, s2, #lam_start, #alpha_start)?;
            for k in 0..state.#labels.k() {
                self.#upd_beta(&mut state, k, rng)?;
            }
            ::std::result::Result::Ok(state)
        }
        fn sweep<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            self.#upd_labels(state, rng)?;
            {
                // every cluster's coefficients and scales at once, each from
                // its own stream (conditionally independent given the labels,
                // the noise and the rate)
                let (__gs, __lambda2) = (#gsig, #lam_val);
                let seed = #p::rand::Rng::next_u64(rng);
                let (cls, stats) = state.#labels.clusters_and_stats_mut();
                #p::dsl::parallel::update_clusters(cls, stats, &mut state.__wqs,
                    || #p::dsl::LinearWorkspace::new(self.__p), seed,
                    |cl, s, ws, stream| self.__update_cluster(cl, s, ws, __gs, __lambda2, stream))?;
            }
            #mean_sync
            self.#upd_sig(state, rng)?;
            #fp_sweep
            #upd_lam_call
            #alpha_call
            #wp_sweep
            #mean_sweep
            ::std::result::Result::Ok(())
        }
        fn log_joint(&self, state: &#state) -> f64 {
            let lambda2 = #lam_val;
            let part = &state.#labels;
            let mut l = 0.0;
            for (cl, s) in part.clusters().iter().zip(part.stats()) {
                let sigma2 = #cl_sig;
                l += s.ln_likelihood(&cl.#bi, sigma2 #fp_lik_mul) #fp_ln_prior
                    + self.__ln_coef_prior(&cl.#bi, #cl_tau, sigma2)
                    + self.__ln_scales_prior(#cl_tau, lambda2)
                    + #csig_prior #ms_ln;
            }
            l + #gsig_prior + self.__ln_rate_prior(lambda2)
                + part.ln_crp(#alpha_val) + #alpha_ln_prior
                #mean_ln_prior
                #wp_ln_joint
        }
        fn scalar_names(&self) -> ::std::vec::Vec<::std::string::String> {
            ::std::vec![::std::string::String::from("K"), #gsig_name #lam_name #alpha_name #wp_names ::std::string::String::from("log_joint")]
        }
        fn record(&self, state: &#state) -> #p::Draw {
            #p::Draw {
                scalars: ::std::vec![state.#labels.k() as f64, #gsig_scalar #lam_scalar #alpha_scalar #wp_values self.log_joint(state)],
                assignments: ::std::option::Option::Some(state.#labels.labels().to_vec()),
                coefficients: state.#labels.clusters().iter().map(|c| c.#beta.clone()).collect(),
            }
        }
    };
    let _ = (&c, &st);
    (
        state_fields,
        extra_items,
        model_fields,
        new_body,
        methods,
        trait_items,
    )
}

/// The tokens of a per-cluster factor of the shared noise variance
/// (`sigma2 * v[c[i]]`); every part is empty without one, so other models
/// expand as before.
#[derive(Default)]
struct FactorParts {
    /// The cluster struct's field.
    field: Option<TokenStream>,
    /// Its initial value in a cluster literal.
    init: Option<TokenStream>,
    /// `* c.v`: the kernel's noise of cluster `c`.
    kernel_mul: Option<TokenStream>,
    /// `/ c.v`: the kernel's scales are the prior variance over the noise.
    kernel_div: Option<TokenStream>,
    /// A new cluster's factor from its prior.
    base_draw: Option<TokenStream>,
    /// `/ cl.v`: a cluster's residuals in the shared variance's conditional.
    rss_div: Option<TokenStream>,
    /// `* cl.v`: cluster `cl`'s likelihood variance from the shared one.
    lik_mul: Option<TokenStream>,
    /// `+ ln p(cl.v)` in `log_joint`.
    ln_prior: Option<TokenStream>,
    /// Prior, conditional and update methods.
    methods: Option<TokenStream>,
    /// The update call in `sweep`.
    sweep_call: Option<TokenStream>,
}

fn factor_parts(
    spec: &Spec,
    p: &TokenStream,
    state: &syn::Ident,
    labels: &syn::Ident,
    beta: &syn::Ident,
) -> FactorParts {
    let Some(f) = &spec.noise.factor else {
        return FactorParts::default();
    };
    let v = &f.name;
    let vs = v.to_string();
    let sig = &spec.noise.name;
    let me = quote!(self);
    let (a, b) = (det(spec, &f.shape, &me), det(spec, &f.scale, &me));
    let c = quote!(#p::dpmm_core);
    let cj = quote!(#c::conjugate);
    let cond = format_ident!("conditional_{}", v);
    let upd = format_ident!("update_{}", v);
    let doc = format!("Factor `{v}` of the noise variance of this cluster (`{sig} * {v}`).");
    let cond_doc = format!(
        "The conditional of cluster `k`'s noise factor `{v}` given the rest: `InvGamma(a + n_k / 2, b + RSS_k / (2 {sig}))` (registry rule `InvGamma x NormalVariance` on the residuals over `{sig}`; the coefficient prior does not involve `{v}`)."
    );
    FactorParts {
        field: Some(quote!(#[doc = #doc] pub #v: f64,)),
        init: Some(quote!(#v: 1.0,)),
        kernel_mul: Some(quote!(* c.#v)),
        kernel_div: Some(quote!(/ c.#v)),
        base_draw: Some(
            quote!(c.#v = #p::dsl::simulate::positive_draw(&self.m.__factor_prior()?, rng);),
        ),
        rss_div: Some(quote!(/ cl.#v)),
        lik_mul: Some(quote!(* cl.#v)),
        ln_prior: Some(quote!(+ self.__ln_factor_prior(cl.#v))),
        methods: Some(quote! {
            /// The prior of the per-cluster noise factor, a registry type.
            fn __factor_prior(&self) -> #p::Result<#c::dist::InvGamma> {
                #p::dsl::simulate::prior_of(#vs, #c::dist::InvGamma::new(#a, #b))
            }
            fn __ln_factor_prior(&self, v: f64) -> f64 {
                self.__factor_prior().map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &v))
            }
            /// [`Self::__draw_beta`] with the likelihood's noise variance
            /// `noise` apart from the prior's `sigma2`.
            #[allow(clippy::too_many_arguments)]
            fn __draw_beta_factor<R: #p::rand::Rng + ?Sized>(
                &self,
                ws: &mut #p::dsl::LinearWorkspace,
                stats: &#p::SuffStats,
                noise: f64,
                sigma2: f64,
                tau2: &#p::nalgebra::DVector<f64>,
                rng: &mut R,
                out: &mut #p::nalgebra::DVector<f64>,
            ) -> #p::Result<()> {
                #p::dsl::linalg::draw_gaussian_coefficients(ws, stats, noise, |__j| self.__var(sigma2, tau2, __j), rng, out)
            }
            /// [`Self::__beta_law`] with the likelihood's noise variance
            /// `noise` apart from the prior's `sigma2`: the prior `N(0, v_j)`
            /// is `N(0, noise t_j)` with `t_j = v_j / noise`.
            fn __beta_law_factor(&self, stats: &#p::SuffStats, noise: f64, sigma2: f64, tau2: &#p::nalgebra::DVector<f64>) -> #p::Result<#c::dist::MvNormalPrecision> {
                let t = #p::nalgebra::DVector::from_fn(self.__p, |__j, _| self.__var(sigma2, tau2, __j) / noise);
                let prior = #cj::ScaledDiagNormal { tau2: &t, sigma2: noise };
                <#cj::ScaledDiagNormal<'_> as #cj::Conjugate<#cj::LinearGaussian>>::posterior(&prior, stats)
            }
            #[doc = #cond_doc]
            pub fn #cond(&self, state: &#state, k: usize) -> #p::Result<#c::dist::InvGamma> {
                let cl = &state.#labels.clusters()[k];
                let s = state.#labels.stat(k);
                let stats = #cj::SquaresStats { n: s.n, ss: s.rss(&cl.#beta) / state.#sig };
                <#c::dist::InvGamma as #cj::Conjugate<#cj::NormalVariance>>::posterior(&self.__factor_prior()?, &stats)
            }
            /// Draw every cluster's noise factor from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                for k in 0..state.#labels.k() {
                    let law = self.#cond(state, k)?;
                    let x = #p::dsl::draw::positive(#vs, #c::dist::Dist::draw(&law, rng))?;
                    state.#labels.clusters_mut()[k].#v = x;
                }
                ::std::result::Result::Ok(())
            }
        }),
        sweep_call: Some(quote!(self.#upd(state, rng)?;)),
    }
}

/// The tokens of a coefficient mean shared across clusters (`beta[j] ~
/// Normal(mu[j], ..)`, `mu[j] ~ Normal(m0, s)`; `dsl::means`); every part is
/// empty without one.
#[derive(Default)]
struct MeanParts {
    /// The cluster's deviation `__b = beta - mu` (what the engine sees).
    field: Option<TokenStream>,
    /// Its initial value in a cluster literal.
    init: Option<TokenStream>,
    /// `mu`, the residual statistics and the engine's factors of them.
    state_fields: Option<TokenStream>,
    /// Their initial values (`mu = 0`: the data's own statistics).
    state_init: Option<TokenStream>,
    /// `beta = mu + __b` for every cluster, after the deviations moved.
    sync: Option<TokenStream>,
    /// The law of `__b` shifted by `mu` (the law of `beta`).
    shift_law: Option<TokenStream>,
    /// Prior, conditional and update methods.
    methods: Option<TokenStream>,
    /// The update call in `sweep`.
    sweep_call: Option<TokenStream>,
    /// `+ ln p(mu)` in `log_joint`.
    ln_prior: Option<TokenStream>,
}

fn mean_parts(
    spec: &Spec,
    p: &TokenStream,
    state: &syn::Ident,
    labels: &syn::Ident,
    beta: &syn::Ident,
    cl_sig: &TokenStream,
    cl_tau: &TokenStream,
) -> MeanParts {
    let Some(m) = &spec.coef.mean else {
        return MeanParts::default();
    };
    let mu = &m.name;
    let mus = mu.to_string();
    let me = quote!(self);
    let (m0, s0) = (det(spec, &m.m0, &me), det(spec, &m.s, &me));
    let c = quote!(#p::dpmm_core);
    let cond = format_ident!("conditional_{}", mu);
    let upd = format_ident!("update_{}", mu);
    let mu_doc = format!("The coefficient mean `{mu}[j]` shared by every cluster.");
    let cond_doc = format!(
        "The conditional of `{mu}[j]` given every cluster's `{beta}[j]` (registry rule `Normal x NormalMeanHetero`: prior precision plus the clusters' prior precisions of `{beta}[j]`)."
    );
    MeanParts {
        field: Some(quote!(#[doc(hidden)] pub __b: #p::nalgebra::DVector<f64>,)),
        init: Some(quote!(__b: #p::nalgebra::DVector::zeros(self.__p),)),
        state_fields: Some(quote! {
            #[doc = #mu_doc] pub #mu: #p::nalgebra::DVector<f64>,
            __mstats: ::std::vec::Vec<#p::SuffStats>,
            __mshared: #c::sparse::LinearShared,
        }),
        state_init: Some(quote! {
            #mu: #p::nalgebra::DVector::zeros(self.__p),
            __mstats: self.__data.stats().to_vec(),
            __mshared: ::std::clone::Clone::clone(&self.__shared),
        }),
        sync: Some(quote!(self.__sync_coefs(state);)),
        shift_law: Some(quote! {
            .and_then(|law| #c::dist::MvNormalPrecision::new(law.mean() + &state.#mu, law.precision_cholesky().clone(), law.scale()))
        }),
        methods: Some(quote! {
            /// The prior of `mu[j]`, a registry type.
            fn __mu_prior(&self, __j: usize) -> #p::Result<#c::dist::Normal> {
                let _ = __j;
                #p::dsl::simulate::prior_of(#mus, #c::dist::Normal::new(#m0, #s0))
            }
            fn __ln_mu_prior(&self, mu: &#p::nalgebra::DVector<f64>) -> f64 {
                (0..self.__p).map(|__j| self.__mu_prior(__j).map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &mu[__j]))).sum::<f64>()
            }
            /// `beta = mu + __b` for every cluster.
            fn __sync_coefs(&self, state: &mut #state) {
                for cl in state.#labels.clusters_mut() {
                    cl.#beta.copy_from(&cl.__b);
                    cl.#beta += &state.#mu;
                }
            }
            /// Every cluster's deviation `__b = beta - mu`, the residual
            /// statistics of `Y - X mu`, the engine's factors of them and every
            /// cluster's statistics, from this model's data.
            fn __reshift(&self, state: &mut #state) -> #p::Result<()> {
                for cl in state.#labels.clusters_mut() {
                    cl.__b.copy_from(&cl.#beta);
                    cl.__b -= &state.#mu;
                }
                state.__mshared = #p::dsl::means::reshift(self.__data.stats(), &state.#mu, &mut state.__mstats)?;
                state.#labels.refresh_stats(&state.__mstats)
            }
            #[doc = #cond_doc]
            pub fn #cond(&self, state: &#state, j: usize) -> #p::Result<#c::dist::Normal> {
                let prior = self.__mu_prior(j)?;
                let flat = self.__is_flat(j);
                #p::dsl::means::mean_law(&prior, state.#labels.clusters().iter().filter(|_| !flat).map(|cl| {
                    (cl.#beta[j], self.__var(#cl_sig, #cl_tau, j))
                }))
            }
            /// Draw every coordinate of the shared mean from its conditional
            /// (the coefficients stay; their deviations and the residual
            /// statistics follow).
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                for j in 0..self.__p {
                    let law = self.#cond(state, j)?;
                    state.#mu[j] = #c::dist::Dist::draw(&law, rng);
                }
                self.__reshift(state)
            }
        }),
        sweep_call: Some(quote!(self.#upd(state, rng)?;)),
        ln_prior: Some(quote!(+ self.__ln_mu_prior(&state.#mu))),
    }
}
