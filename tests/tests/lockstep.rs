//! The lockstep end-to-end suites in one test binary, so that libtest runs their tests side by
//! side on both cores (`cargo test -p tests --test lockstep coordination::` runs one suite; each
//! module says what it covers). Bad input is here too: it starts nothing.

mod bad_input;
mod coordination;
mod export;
mod formation;
mod monitor_alignment;
mod planning;
