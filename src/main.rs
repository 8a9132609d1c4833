//! The `snell` command line: parses arguments and calls the library.

fn main() {
    std::process::exit(snell::cli::main());
}
