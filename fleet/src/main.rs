//! `fleet`: the launcher. See the library docs.
fn main() -> std::process::ExitCode {
    fleet::cli::main()
}
