//! `dem bench`: see [`dem::bench`] for the benchmark bed and its JSON line.

pub use dem::bench::{run, BenchArgs};
