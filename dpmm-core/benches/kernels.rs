//! Criterion benchmarks of the engine's tiled kernels, one call each, at
//! the benchmark shape (rank 44, p = 71; three auxiliaries; 32 clusters):
//! the integrated marginals and their bounds, the Gram block, the blocked
//! Cholesky, the residual sums of squares, also cycling through 474
//! trajectories (cold caches), and the fused Gaussian factor. The inputs
//! come from `dpmm_core::engine::bench_cases` (doc-hidden), where the
//! kernels are visible. Run: `cargo bench -p dpmm-core --bench kernels`.
use criterion::{Criterion, criterion_group, criterion_main};
use dpmm_core::engine::bench_cases::kernel_cases;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("kernels");
    for mut case in kernel_cases() {
        g.bench_function(case.name, |b| b.iter(&mut case.run));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
