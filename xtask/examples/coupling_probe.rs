//! Probe the coupling-validity suite with one model variant:
//! `cargo run --release -p xtask --example coupling_probe -- VARIANT SYSTEM[,SYSTEM…] FRAMES NOISE SEEDS`
//! (VARIANT: `default`, `legacy`, `learn-dynamics`; SYSTEM `all` for every one).

use cgpdm::{CgpdmConfig, DynamicsKernels, FitOptions};
use xtask::coupling::{Case, System, run_case};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let variant = args.first().map_or("default", String::as_str).to_string();
    let systems: Vec<System> = match args.get(1).map(String::as_str) {
        None | Some("all") => System::ALL.to_vec(),
        Some(list) => list
            .split(',')
            .map(|s| System::parse(s).expect("system"))
            .collect(),
    };
    let frames: usize = args.get(2).map_or(300, |s| s.parse().expect("frames"));
    let noise: f64 = args.get(3).map_or(0.02, |s| s.parse().expect("noise"));
    let seeds: u64 = args.get(4).map_or(3, |s| s.parse().expect("seeds"));
    for system in systems {
        for seed in 1..=seeds {
            let case = Case {
                system,
                frames,
                noise,
                seed,
            };
            let v = variant.clone();
            let config = move |parts| match v.as_str() {
                "legacy" => CgpdmConfig::legacy(parts),
                "learn-dynamics" => CgpdmConfig::new(parts)
                    .with_dynamics_kernels(DynamicsKernels::Same(cgpdm::learned_dynamics_kernel())),
                v if v.starts_with("fixed:") => {
                    let parts = parts;
                    let f: Vec<f64> = v[6..].split(':').map(|x| x.parse().unwrap()).collect();
                    let mut k =
                        gp_kernels::AnyKernel::rbf(f[0], 1.0) + gp_kernels::AnyKernel::linear(f[0]);
                    if f[1] > 0.0 {
                        k = k + gp_kernels::AnyKernel::white(f[1]);
                    }
                    k.fix_all(true);
                    CgpdmConfig::new(parts)
                        .with_dynamics_kernels(DynamicsKernels::Same(k))
                        .with_dynamics_gain(false)
                }
                "nogain" => CgpdmConfig::new(parts).with_dynamics_gain(false),
                "gain-nowhite" => {
                    let mut k =
                        gp_kernels::AnyKernel::rbf(1.0, 1.0) + gp_kernels::AnyKernel::linear(1.0);
                    k.fix_all(true);
                    CgpdmConfig::new(parts).with_dynamics_kernels(DynamicsKernels::Same(k))
                }
                _ => CgpdmConfig::new(parts),
            };
            let options = if variant == "legacy" {
                FitOptions::scg_fixed(200).with_back_constraint(None)
            } else if variant == "couplings-only" {
                FitOptions::default().with_mode(cgpdm::TrainingMode::CouplingsOnly)
            } else {
                FitOptions::default()
            };
            let t = std::time::Instant::now();
            match run_case(&case, config, &options) {
                Ok(r) => {
                    let rel: Vec<String> = r
                        .relative
                        .iter()
                        .map(|row| {
                            row.iter()
                                .map(|v| format!("{v:.3e}"))
                                .collect::<Vec<_>>()
                                .join(" ")
                        })
                        .collect();
                    let obs: Vec<String> = r
                        .checks
                        .iter()
                        .map(|c| format!("{}:{}", c.0.category.name(), c.2))
                        .collect();
                    println!(
                        "{case} | {} | {} | it {} conv {} | {:.1}s | {}",
                        if r.passes() { "PASS" } else { "FAIL" },
                        obs.join(","),
                        r.iterations,
                        r.converged,
                        t.elapsed().as_secs_f64(),
                        rel.join(" ; ")
                    );
                }
                Err(e) => println!("{case} | ERROR {e}"),
            }
        }
    }
}
