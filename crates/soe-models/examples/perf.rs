//! Prints `soe_models::perf::measure` as JSON (what `cargo xtask bench` runs in-process), in a
//! rayon pool of `SOE_THREADS` (default 2) threads.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a development tool

fn main() {
    let threads = std::env::var("SOE_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let rows =
        pool.install(|| soe_models::perf::measure(&soe_models::perf::PerfOptions::default()));
    println!("{}", serde_json::to_string_pretty(&rows).unwrap());
}
