//! The `naxle` command-line tool.
fn main() {
    println!("naxle {}", env!("CARGO_PKG_VERSION"));
}
