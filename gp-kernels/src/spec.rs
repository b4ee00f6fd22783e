//! Kernel expressions: `"rbf+linear+white"` parsed into an [`AnyKernel`] (the `--dynamics-kernel`
//! option of the `cgpdm` program, and anyone who takes a kernel from a configuration file).
//!
//! An expression is one or more terms joined by `+` (a sum), each one of the names below, case
//! and surrounding spaces ignored; every term starts at its default initial value:
//!
//! | term | kernel | default |
//! |---|---|---|
//! | `rbf` | [`AnyKernel::rbf`] | variance 1, length-scale 1 |
//! | `linear` | [`AnyKernel::linear`] | variance 1 |
//! | `white` | [`AnyKernel::white`] | variance 0.01 |
//! | `bias` | [`AnyKernel::bias`] | variance 0.1 |
//! | `matern32` | [`AnyKernel::matern32`] | variance 1, length-scale 1 |
//! | `matern52` | [`AnyKernel::matern52`] | variance 1, length-scale 1 |
//!
//! ```
//! use gp_kernels::{AnyKernel, Kernel};
//! let k: AnyKernel = "rbf + linear + white".parse()?;
//! assert_eq!(k.n_params(), 4);
//! assert!("rbf+cosine".parse::<AnyKernel>().is_err());
//! # Ok::<(), gp_kernels::KernelSpecError>(())
//! ```

use std::str::FromStr;

use crate::AnyKernel;

/// The term names of a kernel expression, in the order the documentation lists them.
pub const KERNEL_TERMS: [&str; 6] = ["rbf", "linear", "white", "bias", "matern32", "matern52"];

/// A kernel expression that names no kernel.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("kernel `{spec}`: {reason} (terms: {}, joined by +)", KERNEL_TERMS.join(", "))]
pub struct KernelSpecError {
    /// The expression as given.
    pub spec: String,
    /// What is wrong (`an empty term`, `unknown term \`cosine\``).
    pub reason: String,
}

/// The term `name` (lower case) at its default initial values.
fn term(name: &str) -> Option<AnyKernel> {
    Some(match name {
        "rbf" => AnyKernel::rbf(1.0, 1.0),
        "linear" => AnyKernel::linear(1.0),
        "white" => AnyKernel::white(0.01),
        "bias" => AnyKernel::bias(0.1),
        "matern32" => AnyKernel::matern32(1.0, 1.0),
        "matern52" => AnyKernel::matern52(1.0, 1.0),
        _ => return None,
    })
}

impl FromStr for AnyKernel {
    type Err = KernelSpecError;

    /// The kernel of the expression `s` (see the [module documentation](crate::spec)): one term,
    /// or the sum of the terms joined by `+`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |reason: String| KernelSpecError {
            spec: s.to_string(),
            reason,
        };
        let mut terms = s
            .split('+')
            .map(|t| {
                let name = t.trim().to_ascii_lowercase();
                if name.is_empty() {
                    return Err(err("an empty term".into()));
                }
                term(&name).ok_or_else(|| err(format!("unknown term `{name}`")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(if terms.len() == 1 {
            terms.remove(0)
        } else {
            AnyKernel::sum(terms)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Kernel;

    #[test]
    fn every_term_parses_to_its_constructor_and_sums_keep_their_order() {
        for name in KERNEL_TERMS {
            let k: AnyKernel = name.parse().unwrap();
            assert_eq!(k, term(name).unwrap(), "{name}");
            let upper: AnyKernel = format!("  {}  ", name.to_uppercase()).parse().unwrap();
            assert_eq!(upper, k);
        }
        let k: AnyKernel = "rbf+linear+white".parse().unwrap();
        let want = AnyKernel::sum(vec![
            AnyKernel::rbf(1.0, 1.0),
            AnyKernel::linear(1.0),
            AnyKernel::white(0.01),
        ]);
        assert_eq!(k, want);
        assert_eq!(k.n_params(), 4);
    }

    #[test]
    fn empty_and_unknown_terms_name_the_expression() {
        for (spec, says) in [
            ("", "an empty term"),
            ("rbf+", "an empty term"),
            ("rbf++white", "an empty term"),
            ("rbf+cosine", "unknown term `cosine`"),
        ] {
            let e = spec.parse::<AnyKernel>().unwrap_err();
            assert_eq!(e.spec, spec);
            assert!(e.reason.contains(says), "{spec}: {e}");
            assert!(e.to_string().contains("matern52"), "{e}");
        }
    }
}
