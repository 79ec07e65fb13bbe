//! The `facegreet` binary: all work happens in the library.

fn main() -> std::process::ExitCode {
    facegreet::cli::main()
}
