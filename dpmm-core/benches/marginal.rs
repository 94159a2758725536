//! Criterion benchmarks: marginal (SKELETON: filled by the module owner).
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    c.bench_function("marginal_placeholder", |b| {
        b.iter(|| std::hint::black_box(1 + 1))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
