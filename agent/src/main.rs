//! `agent`: one robot's process. See the library docs.
fn main() -> std::process::ExitCode {
    agent::cli::main()
}
