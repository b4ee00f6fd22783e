//! Sequences and the lagged index: structure, errors, and the scatter gradients by finite differences.

use faer::Mat;
use gpdm::lagged::LaggedIndex;
use gpdm::{GpdmError, Sequences};

fn x_of(n: usize, q: usize) -> Mat<f64> {
    Mat::from_fn(n, q, |i, j| {
        ((i * 7 + j * 3) % 11) as f64 * 0.3 - 1.0 + 0.01 * (i * j) as f64
    })
}

#[test]
fn sequences_are_validated() {
    assert!(Sequences::new(vec![4, 5], 9, 2).is_ok());
    assert_eq!(
        Sequences::new(vec![4, 5], 10, 1),
        Err(GpdmError::LengthsMismatch { sum: 9, n: 10 })
    );
    assert_eq!(
        Sequences::new(vec![4, 2], 6, 2),
        Err(GpdmError::SequenceTooShort {
            index: 1,
            length: 2,
            order: 2
        })
    );
    assert_eq!(Sequences::new(vec![], 0, 1), Err(GpdmError::NoSequences));
    let s = Sequences::new(vec![3, 4, 2], 9, 1).unwrap();
    assert_eq!(s.starts(), &[0, 3, 7]);
    assert_eq!(s.range(1), Some(3..7));
    assert_eq!(s.range(3), None);
    assert_eq!(
        LaggedIndex::new(&Sequences::single(2), 2),
        Err(GpdmError::SequenceTooShort {
            index: 0,
            length: 2,
            order: 2
        })
    );
    assert_eq!(
        LaggedIndex::new(&Sequences::single(5), 3),
        Err(GpdmError::BadOrder { order: 3 })
    );
}

#[test]
fn inputs_and_outputs_never_cross_a_boundary() {
    let seqs = Sequences::new(vec![4, 5], 9, 2).unwrap();
    let x = x_of(9, 2);
    for order in [1, 2] {
        let idx = LaggedIndex::new(&seqs, order).unwrap();
        assert_eq!(idx.n_out(), 9 - 2 * order);
        let expect_init: Vec<usize> = (0..order).chain(4..4 + order).collect();
        assert_eq!(idx.initial_rows(), expect_init.as_slice());
        let mut zin = Mat::zeros(idx.n_out(), 2 * order);
        let mut zout = Mat::zeros(idx.n_out(), 2);
        idx.inputs_into(x.as_ref(), zin.as_mut());
        idx.outputs_into(x.as_ref(), zout.as_mut());
        let outs: Vec<usize> = (order..4).chain(4 + order..9).collect();
        assert_eq!(idx.output_rows(), outs.as_slice());
        for (i, &t) in outs.iter().enumerate() {
            for c in 0..2 {
                assert_eq!(zout[(i, c)], x[(t, c)]);
                for j in 0..order {
                    assert_eq!(zin[(i, j * 2 + c)], x[(t - 1 - j, c)]);
                }
            }
        }
    }
}

/// f(X) = Σ c ∘ sin(Z_in) + 1/2 Σ (Z_out)² ; its gradient by scatter, against central differences.
#[test]
fn scatter_gradients_match_finite_differences() {
    let seqs = Sequences::new(vec![4, 5], 9, 2).unwrap();
    let q = 3;
    for order in [1, 2] {
        let idx = LaggedIndex::new(&seqs, order).unwrap();
        let m = idx.n_out();
        let c = Mat::from_fn(m, order * q, |i, j| {
            0.5 + 0.1 * (i as f64) - 0.2 * (j as f64)
        });
        let f = |x: &Mat<f64>| {
            let mut zin = Mat::zeros(m, order * q);
            let mut zout = Mat::zeros(m, q);
            idx.inputs_into(x.as_ref(), zin.as_mut());
            idx.outputs_into(x.as_ref(), zout.as_mut());
            let mut v = 0.0;
            for i in 0..m {
                for j in 0..order * q {
                    v += c[(i, j)] * zin[(i, j)].sin();
                }
                for j in 0..q {
                    v += 0.5 * zout[(i, j)] * zout[(i, j)];
                }
            }
            v
        };
        let x = x_of(9, q);
        let mut zin = Mat::zeros(m, order * q);
        let mut zout = Mat::zeros(m, q);
        idx.inputs_into(x.as_ref(), zin.as_mut());
        idx.outputs_into(x.as_ref(), zout.as_mut());
        let d_in = Mat::from_fn(m, order * q, |i, j| c[(i, j)] * zin[(i, j)].cos());
        let mut dx = Mat::zeros(9, q);
        idx.scatter_inputs_grad(d_in.as_ref(), dx.as_mut());
        idx.scatter_outputs_grad(zout.as_ref(), dx.as_mut());
        let h = 1e-6;
        for i in 0..9 {
            for j in 0..q {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[(i, j)] += h;
                xm[(i, j)] -= h;
                let fd = (f(&xp) - f(&xm)) / (2.0 * h);
                assert!(
                    (fd - dx[(i, j)]).abs() < 1e-7,
                    "order {order} X[{i},{j}]: {fd} vs {}",
                    dx[(i, j)]
                );
            }
        }
    }
}
