//! The `rocmpc` command.
fn main() {}
