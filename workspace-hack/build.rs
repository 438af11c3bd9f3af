//! Empty: a build script makes Cargo resolve this crate's `[build-dependencies]`, which fixes
//! the features of the dependencies that build scripts and proc macros share (the host side is
//! resolved apart from the rest).
fn main() {}
