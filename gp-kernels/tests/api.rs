//! Parameters, names, fixed marks, serde and typed errors.

use faer::{Mat, mat};
use gp_kernels::{AnyKernel, Kernel, KernelError};

fn model_kernel() -> AnyKernel {
    AnyKernel::white(0.01)
        + AnyKernel::scale_fixed(
            2.0,
            AnyKernel::on_columns(vec![0, 2], AnyKernel::rbf_ard(1.0, &[0.5, 0.25]).unwrap())
                .unwrap(),
        )
        + AnyKernel::linear(3.0)
}

#[test]
fn flat_layout_and_names() {
    let k = model_kernel();
    assert_eq!(
        k.param_names(),
        [
            "sum[0].white.variance",
            "sum[1].scale.factor",
            "sum[1].scale.on_columns.rbf.variance",
            "sum[1].scale.on_columns.rbf.lengthscale[0]",
            "sum[1].scale.on_columns.rbf.lengthscale[1]",
            "sum[2].linear.variance",
        ]
    );
    let want = [0.01f64, 2.0, 1.0, 0.5, 0.25, 3.0].map(f64::ln);
    let got = k.params();
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-15);
    }
    assert_eq!(k.input_dim(), Some(3));
}

#[test]
fn set_params_round_trip() {
    let mut k = model_kernel();
    let p: Vec<f64> = (0..k.n_params()).map(|i| 0.1 * i as f64 - 0.2).collect();
    k.set_params(&p).unwrap();
    assert_eq!(k.params(), p);
}

#[test]
fn fixed_marks() {
    let mut k = model_kernel();
    assert_eq!(k.fixed_mask(), [false, true, false, false, false, false]);
    k.set_fixed(4, true).unwrap();
    k.set_fixed(1, false).unwrap();
    assert_eq!(k.fixed_mask(), [false, false, false, false, true, false]);
    k.fix_all(true);
    assert!(k.fixed_mask().iter().all(|&f| f));
    assert_eq!(
        k.set_fixed(6, true),
        Err(KernelError::ParamIndex {
            kernel: "sum",
            index: 6,
            n_params: 6
        })
    );
}

#[test]
fn serde_round_trip_keeps_values_and_marks() {
    let mut k = model_kernel() * AnyKernel::matern32(0.3, 1.7) + AnyKernel::bias(0.5);
    k.set_fixed(0, true).unwrap();
    let json = serde_json::to_string(&k).unwrap();
    let back: AnyKernel = serde_json::from_str(&json).unwrap();
    assert_eq!(back, k);
    assert_eq!(back.params(), k.params());
    assert_eq!(back.fixed_mask(), k.fixed_mask());
}

#[test]
fn tampered_file_is_reported_by_validate() {
    let json = serde_json::to_string(&AnyKernel::rbf(1.0, 1.0)).unwrap();
    let bad = json.replace("\"fixed\":[false,false]", "\"fixed\":[false]");
    assert_ne!(bad, json);
    let k: AnyKernel = serde_json::from_str(&bad).unwrap();
    assert!(matches!(
        k.validate(),
        Err(KernelError::Invalid { kernel: "rbf", .. })
    ));
    // Evaluation refuses it too.
    let x = mat![[0.0]];
    assert!(k.gram(x.as_ref()).is_err());
}

#[test]
fn wrong_input_columns() {
    let x = Mat::<f64>::zeros(3, 2);
    let ard = AnyKernel::rbf_ard(1.0, &[1.0, 1.0, 1.0]).unwrap();
    assert_eq!(
        ard.gram(x.as_ref()).unwrap_err(),
        KernelError::InputDim {
            kernel: "rbf",
            expected: 3,
            got: 2
        }
    );
    let on = AnyKernel::on_columns(vec![0, 4], AnyKernel::rbf(1.0, 1.0)).unwrap();
    assert_eq!(
        on.gram(x.as_ref()).unwrap_err(),
        KernelError::InputDim {
            kernel: "on_columns",
            expected: 5,
            got: 2
        }
    );
    let wide = Mat::<f64>::zeros(2, 3);
    assert!(matches!(
        AnyKernel::rbf(1.0, 1.0).cross(x.as_ref(), wide.as_ref()),
        Err(KernelError::InputDim {
            expected: 2,
            got: 3,
            ..
        })
    ));
    // A column count checked inside a combinator is reported by the inner kernel.
    let lin = AnyKernel::linear_ard(&[1.0, 1.0, 1.0]).unwrap() + AnyKernel::bias(1.0);
    assert!(matches!(
        lin.diag(Mat::<f64>::zeros(3, 4).as_ref()),
        Err(KernelError::InputDim {
            kernel: "linear",
            expected: 3,
            got: 4
        })
    ));
}

#[test]
fn wrong_parameter_length_and_non_finite_values() {
    let mut k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::white(0.1);
    assert_eq!(
        k.set_params(&[0.0, 0.0]),
        Err(KernelError::ParamLength {
            kernel: "sum",
            expected: 3,
            got: 2
        })
    );
    match k.set_params(&[0.0, f64::NAN, 0.0]) {
        Err(KernelError::NonFiniteParam { name, .. }) => assert_eq!(name, "sum[0].rbf.lengthscale"),
        other => panic!("{other:?}"),
    }
    // The failed calls left the kernel as it was.
    assert_eq!(k.params(), [0.0, 0.0, 0.1f64.ln()]);
    // A non-positive constructor argument is caught by validate and by evaluation.
    let bad = AnyKernel::scale(-1.0, AnyKernel::bias(1.0));
    match bad.validate() {
        Err(KernelError::NonFiniteParam {
            kernel: "scale",
            name,
            ..
        }) => {
            assert_eq!(name, "scale.factor")
        }
        other => panic!("{other:?}"),
    }
    assert!(bad.gram(Mat::<f64>::zeros(2, 1).as_ref()).is_err());
    let x = Mat::<f64>::zeros(2, 1);
    let mut dtheta = vec![0.0; 2];
    let mut dx = Mat::zeros(2, 1);
    assert_eq!(
        k.backprop_gram(
            x.as_ref(),
            Mat::zeros(2, 2).as_ref(),
            &mut dtheta,
            dx.as_mut()
        ),
        Err(KernelError::ParamLength {
            kernel: "sum",
            expected: 3,
            got: 2
        })
    );
}

#[test]
fn non_finite_inputs_and_wrong_buffers() {
    let k = AnyKernel::rbf(1.0, 1.0);
    let x = mat![[0.0, 1.0], [f64::INFINITY, 2.0]];
    assert_eq!(
        k.gram(x.as_ref()).unwrap_err(),
        KernelError::NonFiniteInput {
            kernel: "rbf",
            what: "x",
            row: 1,
            col: 0
        }
    );
    let ok = Mat::<f64>::zeros(3, 2);
    let mut out = Mat::zeros(3, 2);
    assert!(matches!(
        k.gram_into(ok.as_ref(), out.as_mut()),
        Err(KernelError::Shape {
            rows: 3,
            cols: 3,
            got_rows: 3,
            got_cols: 2,
            ..
        })
    ));
    let mut d = vec![0.0; 2];
    assert!(matches!(
        k.diag_into(ok.as_ref(), &mut d),
        Err(KernelError::Shape { .. })
    ));
    let (mut dtheta, mut dx) = (vec![0.0; 2], Mat::zeros(3, 2));
    assert!(matches!(
        k.backprop_diag(ok.as_ref(), &d, &mut dtheta, dx.as_mut()),
        Err(KernelError::Shape {
            what: "dl_ddiag",
            ..
        })
    ));
    assert!(matches!(
        k.backprop_diag(x.as_ref(), &d, &mut dtheta, dx.as_mut()),
        Err(KernelError::NonFiniteInput { row: 1, .. })
    ));
    assert!(matches!(
        k.backprop_white_variance(1.0, &mut [0.0; 3]),
        Err(KernelError::ParamLength { .. })
    ));
}

#[test]
fn white_variance_of_sums_scalings_and_products() {
    let k = AnyKernel::rbf(1.0, 1.0)
        + AnyKernel::white(0.25)
        + AnyKernel::scale(3.0, AnyKernel::white(0.5) + AnyKernel::bias(2.0));
    assert!((k.white_variance().unwrap() - 1.75).abs() < 1e-15);
    assert_eq!(AnyKernel::linear(1.0).white_variance().unwrap(), 0.0);
    let p = AnyKernel::rbf(1.0, 1.0) * (AnyKernel::bias(1.0) + AnyKernel::white(0.1));
    assert!(matches!(
        p.white_variance(),
        Err(KernelError::Invalid {
            kernel: "product",
            ..
        })
    ));
    let mut bad = AnyKernel::white(0.1);
    let _ = bad.set_params(&[f64::NAN]);
    assert!(
        bad.white_variance().is_ok(),
        "set_params refuses NaN, the kernel is unchanged"
    );
}

#[test]
fn invalid_constructions() {
    assert!(matches!(
        AnyKernel::rbf_ard(1.0, &[]),
        Err(KernelError::Invalid { .. })
    ));
    assert!(matches!(
        AnyKernel::linear_ard(&[]),
        Err(KernelError::Invalid { .. })
    ));
    assert!(matches!(
        AnyKernel::on_columns(vec![], AnyKernel::bias(1.0)),
        Err(KernelError::Invalid { .. })
    ));
    assert!(matches!(
        AnyKernel::sum(vec![]).validate(),
        Err(KernelError::Invalid { .. })
    ));
    assert!(matches!(
        AnyKernel::product(vec![]).validate(),
        Err(KernelError::Invalid { .. })
    ));
    // An ARD kernel reading more columns than were chosen for it.
    let k = AnyKernel::on_columns(vec![1], AnyKernel::linear_ard(&[1.0, 1.0]).unwrap()).unwrap();
    assert!(matches!(
        k.validate(),
        Err(KernelError::Invalid {
            kernel: "on_columns",
            ..
        })
    ));
}

#[test]
fn backprop_adds_into_the_buffers() {
    let k = AnyKernel::rbf(1.0, 0.8) + AnyKernel::linear(0.5);
    let x = Mat::from_fn(4, 2, |i, j| i as f64 * 0.3 - j as f64 * 0.5);
    let g = Mat::from_fn(4, 4, |i, j| (i + 2 * j) as f64 * 0.1);
    let mut t1 = vec![0.0; 3];
    let mut d1 = Mat::zeros(4, 2);
    k.backprop_gram(x.as_ref(), g.as_ref(), &mut t1, d1.as_mut())
        .unwrap();
    let mut t2 = vec![1.0; 3];
    let mut d2 = Mat::from_fn(4, 2, |_, _| 1.0);
    k.backprop_gram(x.as_ref(), g.as_ref(), &mut t2, d2.as_mut())
        .unwrap();
    for i in 0..3 {
        assert!((t2[i] - t1[i] - 1.0).abs() < 1e-12);
    }
    for i in 0..4 {
        for j in 0..2 {
            assert!((d2[(i, j)] - d1[(i, j)] - 1.0).abs() < 1e-12);
        }
    }
}
