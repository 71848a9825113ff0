//! One module per subcommand, each with a `run(args)` function.

pub mod check;
pub mod export;
pub mod info;
pub mod plot;
pub mod presets;
pub mod run;
pub mod sweep;
