//! `cargo xtask <command>`.
fn main() {
    println!("xtask: nothing yet");
}
