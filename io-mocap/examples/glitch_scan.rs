//! Prints the glitch report of every BVH file given on the command line.
//!
//! ```sh
//! cargo run -p io-mocap --example glitch_scan -- data/*.bvh
//! ```

fn main() {
    for path in std::env::args().skip(1) {
        match io_mocap::bvh::Bvh::from_file_with(&path, &Default::default()) {
            Ok(r) => println!("{path}: {}", r.bvh.glitches(&Default::default())),
            Err(e) => println!("{path}: {e}"),
        }
    }
}
