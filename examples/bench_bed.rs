//! Runs the benchmark bed without the CLI: `cargo run --release --example bench_bed -- NX NY STEPS THREADS`.

fn main() -> anyhow::Result<()> {
    dem::link();
    let a: Vec<String> = std::env::args().collect();
    let get = |k: usize, d: usize| a.get(k).and_then(|s| s.parse().ok()).unwrap_or(d);
    let args = dem::bench::BenchArgs {
        nx: get(1, 1),
        ny: get(2, 1),
        steps: get(3, 1000) as u64,
        threads: get(4, 1),
        warmup: 200,
        law: a.get(5).cloned().unwrap_or_else(|| "hertz_mindlin".into()),
        bed: None,
    };
    println!("{}", dem::bench::run(&args)?);
    Ok(())
}
