//! The `cgpdm` command line (placeholder; the CLI engineer replaces it).

fn main() {
    eprintln!("cgpdm: the command line is not written yet");
    std::process::exit(2);
}
