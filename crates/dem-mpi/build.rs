//! No build step: the script exists so that the build-dependency in `Cargo.toml` (the macro
//! helper's features, shared with and without the `mpi` feature) is part of the build.
fn main() {}
