//! Times the C3D reader on a file whose parameter section holds many parameters (the
//! numbered-label pattern `LABELS`, `LABELS2`, … and repeated group records), to show that
//! parsing is linear in the number of parameters.
//!
//! ```sh
//! cargo run --release -p io-mocap --example c3d_many_parameters
//! ```

#[path = "../tests/common/many_params.rs"]
mod many_params;

use std::time::Instant;

fn main() {
    println!("parameters  groups  bytes      read (s)");
    for (groups, n) in [(2_000, 10_000), (10_000, 50_000), (20_000, 100_000)] {
        let bytes = many_params::many_parameters_c3d(groups, n);
        let t0 = Instant::now();
        let c = io_mocap::c3d::read_c3d(&bytes).expect("the generated file reads");
        let s = t0.elapsed().as_secs_f64();
        assert_eq!(
            c.parameters.group("POINT").map(|g| g.parameters.len()),
            Some(n)
        );
        println!("{n:>10}  {groups:>6}  {:>9}  {s:.3}", bytes.len());
    }
}
