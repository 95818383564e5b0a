//! A `dem` command line that knows the example law: the whole binary of a downstream crate.
//! `cargo run -p dem-custom-law --bin dem-custom -- run examples/custom-law/scenarios/drop.toml`.

fn main() -> std::process::ExitCode {
    dem_cli::main_with(dem_custom_law::link)
}
