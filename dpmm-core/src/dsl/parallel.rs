//! Per-cluster updates of a generated mixture in parallel
//! ([`update_clusters`]). Given the labels and the shared parameters
//! (noise, rate), the clusters' own parameters are conditionally
//! independent, so updating them all at once is the same Gibbs block as
//! updating them one after another; each cluster draws from its own random
//! stream, seeded by one number from the chain's generator and the
//! cluster's index, so the result is the same at any number of threads (as
//! in [`crate::sparse::SparseDpmm`]).

use crate::data::SuffStats;
use crate::error::Result;
use rand::rngs::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// Run `update(cluster_k, stats_k, workspace_k, stream_k)` for every
/// cluster `k` in parallel, where `stream_k` is the xoshiro256++ stream of
/// `(seed, k)`. `workspaces` keeps one workspace per cluster across sweeps
/// (grown with `make`), so a sweep does not allocate. Errors with the error
/// of the first failing cluster in index order, at any number of threads
/// (the other clusters may have been updated).
///
/// ```
/// use dpmm_core::data::SuffStats;
/// use rand::RngExt;
/// let mut clusters = vec![0.0_f64; 5];
/// let stats = vec![SuffStats::zeros(1); 5];
/// let mut workspaces: Vec<()> = Vec::new();
/// let run = |clusters: &mut Vec<f64>, workspaces: &mut Vec<()>| {
///     dpmm_core::dsl::parallel::update_clusters(clusters, &stats, workspaces, || (), 7, |c, _s, _w, rng| {
///         *c = rng.random::<f64>();
///         Ok(())
///     })
/// };
/// run(&mut clusters, &mut workspaces).unwrap();
/// let first = clusters.clone();
/// run(&mut clusters, &mut workspaces).unwrap();
/// assert_eq!(clusters, first); // the same seed gives the same draws
/// assert_eq!(workspaces.len(), 5);
/// ```
pub fn update_clusters<C, W, F>(
    clusters: &mut [C],
    stats: &[SuffStats],
    workspaces: &mut Vec<W>,
    make: impl Fn() -> W,
    seed: u64,
    update: F,
) -> Result<()>
where
    C: Send,
    W: Send,
    F: Fn(&mut C, &SuffStats, &mut W, &mut Xoshiro256PlusPlus) -> Result<()> + Sync,
{
    if workspaces.len() < clusters.len() {
        workspaces.resize_with(clusters.len(), make);
    }
    clusters
        .par_iter_mut()
        .zip(stats.par_iter())
        .zip(workspaces.par_iter_mut())
        .enumerate()
        .map(|(k, ((c, s), w))| {
            let mut stream = crate::sparse::indexed_stream(seed, k);
            update(c, s, w, &mut stream)
        })
        .find_first(Result::is_err)
        .unwrap_or(Ok(()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::DpmmError;

    /// With clusters 3 and 40 failing, and cluster 2 slow (so that 40 fails
    /// first in time), the error is cluster 3's on one thread and on two,
    /// every time.
    #[test]
    fn reports_the_first_failure_in_index_order() {
        let stats = vec![SuffStats::zeros(1); 64];
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for _ in 0..20 {
                let mut clusters: Vec<usize> = (0..64).collect();
                let mut ws: Vec<()> = Vec::new();
                let err = pool
                    .install(|| {
                        update_clusters(
                            &mut clusters,
                            &stats,
                            &mut ws,
                            || (),
                            1,
                            |c, _, _, _| {
                                if *c == 2 {
                                    std::thread::sleep(std::time::Duration::from_millis(2));
                                }
                                if *c == 3 || *c == 40 {
                                    Err(DpmmError::Numerical {
                                        context: format!("cluster {c}"),
                                    })
                                } else {
                                    Ok(())
                                }
                            },
                        )
                    })
                    .unwrap_err();
                assert!(err.to_string().contains("cluster 3"), "{err}");
            }
        }
    }
}
