//! No code. This crate only depends, with fixed features, on dependencies that the default
//! build and the `rerun` build share.
//!
//! Cargo resolves a dependency's features once per build from everything in that build, so a
//! crate that two builds ask different features of is compiled twice, and so is every crate
//! above it. The Rerun SDK asks more of `serde`, `proc-macro2`, `syn`, `rustls` and a few others
//! than the rest of fleet does, on the target and on the host (build scripts, proc macros);
//! without this crate, `cargo build --features rerun` after `cargo build` recompiled nearly
//! every dependency (Zenoh and iceoryx2 included) instead of adding the SDK's own. `fleet` depends on this crate, so both builds resolve the union of both
//! feature sets (the pattern `cargo hakari` automates). `scripts/workspace-hack.py` writes its
//! `Cargo.toml` from Cargo's unit graph of CI's builds when a dependency changes, and CI runs it
//! with `--check`.
