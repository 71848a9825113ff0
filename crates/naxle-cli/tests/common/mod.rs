//! Helpers shared by the CLI's integration tests (each test binary includes this module with
//! `mod common;` and uses what it needs).
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Runs the `naxle` binary with `args` in `dir` and waits for it.
pub fn naxle(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_naxle"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the naxle binary runs")
}

/// The standard error of a finished command, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
