//! The `leverarm` command line.
fn main() {}
