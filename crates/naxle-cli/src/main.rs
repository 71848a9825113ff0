//! The `naxle` binary: a thin wrapper over [`naxle_cli::main_from_args`], where the tool lives
//! (the Python package's `naxle` console script calls the same function).

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(naxle_cli::main_from_args(std::env::args_os()))
}
