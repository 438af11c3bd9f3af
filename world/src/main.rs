//! `world`: the simulator process. See the library docs.
fn main() -> std::process::ExitCode {
    world::cli::main()
}
