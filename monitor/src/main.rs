//! `monitor`: the observer process. See the library docs.
fn main() -> std::process::ExitCode {
    monitor::cli::main()
}
