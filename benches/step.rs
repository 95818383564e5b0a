//! Criterion benchmarks of one whole time step of the 10k benchmark bed (Hertz-Mindlin), on one
//! thread and on two, and of one neighbour rebuild (cell sort, pair search, history carry-over)
//! of the 100k bed on one thread. Throughput is reported per particle.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bed(threads: usize) -> (rayon::ThreadPool, dem::core::Simulation) {
    tiled_bed(1, threads)
}

fn tiled_bed(nx: usize, threads: usize) -> (rayon::ThreadPool, dem::core::Simulation) {
    dem::link();
    let args = dem::bench::BenchArgs {
        nx,
        ny: 1,
        steps: 0,
        threads,
        warmup: 0,
        law: "hertz_mindlin".into(),
        bed: None,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    let mut sim = pool.install(|| dem::bench::build_bed(&args)).expect("bench bed");
    pool.install(|| sim.run(200)).expect("warm-up");
    (pool, sim)
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_bed10k");
    g.throughput(Throughput::Elements(10_000));
    g.sample_size(20);
    for threads in [1usize, 2] {
        let (pool, mut sim) = bed(threads);
        g.bench_function(format!("hertz_mindlin_{threads}t"), |b| {
            b.iter(|| pool.install(|| sim.step()).expect("step"))
        });
    }
    g.finish();
}

fn rebuild(c: &mut Criterion) {
    let mut g = c.benchmark_group("rebuild_bed100k");
    g.throughput(Throughput::Elements(100_000));
    g.sample_size(10);
    let (pool, mut sim) = tiled_bed(10, 1);
    g.bench_function("hertz_mindlin_1t", |b| b.iter(|| pool.install(|| sim.rebuild()).expect("rebuild")));
    g.finish();
}

criterion_group!(benches, step, rebuild);
criterion_main!(benches);
