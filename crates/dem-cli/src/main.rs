//! The `dem` binary: the command line of [`dem_cli`] with the built-in plugins.

fn main() -> std::process::ExitCode {
    dem_cli::main_with(|| {})
}
