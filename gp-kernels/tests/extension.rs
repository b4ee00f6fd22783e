//! Kernels written outside the crate: values against their formulas, their place in trees
//! (names, fixed marks, errors, equality), saving, and checks of `gp_kernels::testing` that
//! must fail on a broken kernel.

mod common;

use common::{Polynomial, RationalQuadratic, polynomial, rational_quadratic};
use faer::{Mat, MatMut, MatRef};
use gp_kernels::testing::{
    CheckError, Quantity, Tolerance, Variable, check_consistency, check_gradients, check_psd,
};
use gp_kernels::{AnyKernel, Custom, CustomKernel, Kernel, KernelError, Stationary};

fn inputs(n: usize, d: usize) -> Mat<f64> {
    Mat::from_fn(n, d, |i, j| ((i as f64 + 0.4) * (j as f64 + 1.1)).sin())
}

fn row(x: MatRef<'_, f64>, i: usize) -> Vec<f64> {
    (0..x.ncols()).map(|c| x[(i, c)]).collect()
}

#[test]
fn custom_kernel_values_follow_its_formula_alone_and_in_trees() {
    let (a, b) = (inputs(5, 2), inputs(4, 2));
    let p = |x: &[f64], y: &[f64]| {
        let dot: f64 = x.iter().zip(y).map(|(x, y)| x * y).sum();
        (0.6 * dot + 0.8f64).powi(2)
    };
    let node = Custom::new(Polynomial::new(0.6, 0.8));
    let k = node.cross(a.as_ref(), b.as_ref()).unwrap();
    let gram = node.gram(a.as_ref()).unwrap();
    let diag = node.diag(a.as_ref()).unwrap();
    for i in 0..5 {
        for j in 0..4 {
            let want = p(&row(a.as_ref(), i), &row(b.as_ref(), j));
            assert!((k[(i, j)] - want).abs() < 1e-14 * want.max(1.0));
        }
        let want = p(&row(a.as_ref(), i), &row(a.as_ref(), i));
        assert!((gram[(i, i)] - want).abs() < 1e-14 * want.max(1.0));
        assert!((diag[i] - want).abs() < 1e-14 * want.max(1.0));
    }
    // In a tree: 2 · poly on column 1, plus the bias.
    let tree = AnyKernel::scale(
        2.0,
        AnyKernel::on_columns(vec![1], polynomial(0.6, 0.8)).unwrap(),
    ) + AnyKernel::bias(0.5);
    let kt = tree.cross(a.as_ref(), b.as_ref()).unwrap();
    let want = 2.0 * p(&[a[(3, 1)]], &[b[(2, 1)]]) + 0.5;
    assert!((kt[(3, 2)] - want).abs() < 1e-13);
}

#[test]
fn user_profile_values_follow_its_formula() {
    let x = inputs(4, 3);
    let k = Stationary::<RationalQuadratic>::isotropic(1.7, 0.8);
    let kk = k.gram(x.as_ref()).unwrap();
    let (xi, xj) = (row(x.as_ref(), 0), row(x.as_ref(), 3));
    let r2: f64 = xi.iter().zip(&xj).map(|(a, b)| (a - b) * (a - b)).sum();
    let want = 1.7 * (1.0 + r2 / (4.0 * 0.64)).powi(-2);
    assert!((kk[(0, 3)] - want).abs() < 1e-14);
    assert_eq!(
        rational_quadratic(1.7, 0.8).gram(x.as_ref()).unwrap(),
        kk,
        "boxed in a tree it evaluates the same"
    );
}

#[test]
fn user_kernels_pass_the_checks_alone_and_in_trees() {
    let x = inputs(7, 2);
    let trees = [
        polynomial(0.5, 1.3),
        rational_quadratic(0.9, 1.2),
        polynomial(0.4, 0.7) * AnyKernel::rbf(1.0, 1.5) + AnyKernel::white(0.1),
        AnyKernel::scale_fixed(
            0.5,
            AnyKernel::on_columns(vec![1, 0], rational_quadratic(1.1, 0.6)).unwrap(),
        ) + AnyKernel::linear(0.3) * polynomial(0.2, 1.0),
    ];
    for k in &trees {
        check_gradients(k, x.as_ref(), &Tolerance::default()).unwrap_or_else(|e| panic!("{e}"));
        check_psd(k, x.as_ref()).unwrap_or_else(|e| panic!("{e}"));
        check_consistency(k, x.as_ref()).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn names_fixed_marks_and_parameters_of_user_kernels() {
    let mut k = AnyKernel::white(0.1) + polynomial(0.5, 2.0) + rational_quadratic(1.0, 0.5);
    assert_eq!(
        k.param_names(),
        [
            "sum[0].white.variance",
            "sum[1].polynomial.variance",
            "sum[1].polynomial.offset",
            "sum[2].rational_quadratic.variance",
            "sum[2].rational_quadratic.lengthscale",
        ]
    );
    k.set_fixed(2, true).unwrap();
    k.set_fixed(4, true).unwrap();
    assert_eq!(k.fixed_mask(), [false, false, true, false, true]);
    let p = [0.1, -0.2, 0.3, -0.4, 0.5];
    k.set_params(&p).unwrap();
    assert_eq!(k.params(), p);
    // The user's kernel is reachable, with the parameters set through the tree.
    let AnyKernel::Sum(s) = &k else {
        panic!("{k:?}")
    };
    let AnyKernel::Boxed(b) = &s.terms()[1] else {
        panic!("{s:?}")
    };
    assert_eq!(b.name(), "polynomial");
    let poly = b.downcast_ref::<Custom<Polynomial>>().unwrap().kernel();
    assert_eq!((poly.log_v, poly.log_c), (-0.2, 0.3));
    assert!(b.downcast_ref::<Custom<RationalQuadratic>>().is_none());
}

#[test]
fn boxed_kernels_clone_and_compare_by_value_and_type() {
    let k = polynomial(0.5, 2.0);
    assert_eq!(k.clone(), k);
    assert_ne!(polynomial(0.5, 2.1), k);
    assert_ne!(rational_quadratic(0.5, 2.0), k);
    let mut fixed = k.clone();
    fixed.fix_all(true);
    assert_ne!(fixed, k, "the fixed marks are part of the node");
}

#[test]
fn user_kernels_get_the_checks_of_the_public_surface() {
    let mut k = polynomial(0.5, 2.0);
    assert_eq!(
        k.set_params(&[0.0]),
        Err(KernelError::ParamLength {
            kernel: "polynomial",
            expected: 2,
            got: 1
        })
    );
    match polynomial(-1.0, 2.0).gram(inputs(2, 1).as_ref()) {
        Err(KernelError::NonFiniteParam { name, .. }) => assert_eq!(name, "polynomial.variance"),
        other => panic!("{other:?}"),
    }
    let nan = Mat::from_fn(2, 1, |i, _| if i == 1 { f64::NAN } else { 0.0 });
    assert!(matches!(
        k.gram(nan.as_ref()),
        Err(KernelError::NonFiniteInput {
            kernel: "polynomial",
            row: 1,
            ..
        })
    ));
    assert_eq!(k.white_variance(), Ok(0.0));
}

#[test]
fn a_tree_with_a_user_kernel_is_refused_by_serde_with_its_name() {
    let k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::scale(2.0, polynomial(0.5, 2.0));
    let err = serde_json::to_string(&k).unwrap_err().to_string();
    assert!(err.contains("kernel `polynomial`"), "{err}");
    assert!(err.contains("no saved form"), "{err}");
    // The built-in part alone still saves, and nothing deserialises to a boxed node.
    let json = serde_json::to_string(&AnyKernel::rbf(1.0, 1.0)).unwrap();
    assert!(serde_json::from_str::<AnyKernel>(r#"{"boxed":null}"#).is_err());
    assert!(serde_json::from_str::<AnyKernel>(&json).is_ok());
}

/// The polynomial kernel with a wrong offset gradient (half of it), and optionally a wrong
/// sign of the whole kernel (not PSD).
#[derive(Debug, Clone, PartialEq)]
struct Broken {
    inner: Polynomial,
    negate: bool,
}

impl CustomKernel for Broken {
    fn name(&self) -> &'static str {
        "broken"
    }
    fn n_params(&self) -> usize {
        2
    }
    fn param_name(&self, index: usize) -> String {
        self.inner.param_name(index)
    }
    fn params_into(&self, out: &mut [f64]) {
        self.inner.params_into(out)
    }
    fn set_params(&mut self, params: &[f64]) {
        self.inner.set_params(params)
    }
    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        let sign = if self.negate { -1.0 } else { 1.0 };
        self.inner.add_cross(a, b, sign * alpha, out)
    }
    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        let sign = if self.negate { -1.0 } else { 1.0 };
        let mut mine = [0.0; 2];
        self.inner
            .backprop_cross(a, b, g, sign * alpha, &mut mine, da)?;
        dtheta[0] += mine[0];
        dtheta[1] += 0.5 * mine[1];
        Ok(())
    }
}

#[test]
fn the_checks_fail_on_a_broken_kernel() {
    let x = inputs(6, 2);
    let broken = Broken {
        inner: Polynomial::new(0.5, 1.5),
        negate: false,
    };
    let k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::custom(broken.clone());
    match check_gradients(&k, x.as_ref(), &Tolerance::default()) {
        Err(CheckError::Gradient {
            quantity: Quantity::Gram,
            variable: Variable::Param { index: 3, name },
            analytic,
            finite_difference,
        }) => {
            assert_eq!(name, "sum[1].broken.offset");
            assert!((analytic - 0.5 * finite_difference).abs() < 1e-6 * finite_difference.abs());
        }
        other => panic!("{other:?}"),
    }
    let negative = AnyKernel::custom(Broken {
        negate: true,
        ..broken
    });
    assert!(matches!(
        check_psd(&negative, x.as_ref()),
        Err(CheckError::NotPositiveSemiDefinite { .. })
    ));
}
