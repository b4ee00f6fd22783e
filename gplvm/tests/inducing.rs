//! Initial inducing inputs: the evenly spaced subsample and k-means.

use faer::Mat;
use gplvm::GplvmError;
use gplvm::inducing::{kmeans, subsample};

#[test]
fn subsample_takes_evenly_spaced_rows() {
    let x = Mat::from_fn(10, 2, |i, c| (i * 10 + c) as f64);
    let z = subsample(x.as_ref(), 4).unwrap();
    let rows: Vec<f64> = (0..4).map(|i| z[(i, 0)] / 10.0).collect();
    assert_eq!(rows, [0.0, 2.0, 5.0, 7.0]);
    assert_eq!(subsample(x.as_ref(), 10).unwrap(), x);
}

#[test]
fn kmeans_finds_the_centres_of_separated_clusters() {
    // Three clusters (50, 10 and 10 points) recorded one after the other: the evenly spaced
    // start puts all three centres in the large cluster, and k-means moves them out.
    let centres = [[0.0, 0.0], [5.0, 1.0], [-3.0, 4.0]];
    let sizes = [50, 10, 10];
    let mut rows = Vec::new();
    for (c, &size) in centres.iter().zip(&sizes) {
        for k in 0..size {
            let t = k as f64 * 2.399;
            rows.push([c[0] + 0.3 * t.cos(), c[1] + 0.3 * t.sin()]);
        }
    }
    let x = Mat::from_fn(rows.len(), 2, |i, c| rows[i][c]);
    let z = kmeans(x.as_ref(), 3, 20).unwrap();
    for c in centres {
        let nearest = (0..3)
            .map(|k| ((z[(k, 0)] - c[0]).powi(2) + (z[(k, 1)] - c[1]).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(nearest < 0.2, "no centre near {c:?}: {z:?}");
    }
    let s = subsample(x.as_ref(), 3).unwrap();
    let in_first = (0..3).filter(|&k| s[(k, 0)].abs() < 1.0).count();
    assert_eq!(in_first, 3, "the start is all in the large cluster");
}

#[test]
fn counts_outside_one_to_n_are_errors() {
    let x = Mat::<f64>::zeros(5, 2);
    for m in [0, 6] {
        assert!(matches!(
            kmeans(x.as_ref(), m, 3),
            Err(GplvmError::InvalidSetting {
                name: "inducing",
                ..
            })
        ));
    }
    // Identical inputs: k-means returns (duplicated) centres, not an error.
    assert_eq!(kmeans(x.as_ref(), 3, 3).unwrap(), Mat::<f64>::zeros(3, 2));
}
