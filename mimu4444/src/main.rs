//! `leverarm-mimu4444 --data DIR --out OUT` (`mimu4444/README.md`).

fn main() {}
