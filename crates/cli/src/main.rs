//! The `slung` binary; everything lives in the library half of this crate.
fn main() -> std::process::ExitCode {
    slung_cli::main()
}
