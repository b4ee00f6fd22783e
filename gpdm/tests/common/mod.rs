//! Helpers shared by the integration tests: independent reference formulas.

use faer::Mat;

pub fn inverse_and_logdet(k: &Mat<f64>) -> (Mat<f64>, f64) {
    let n = k.nrows();
    let mut a = k.clone();
    let mut inv = Mat::<f64>::identity(n, n);
    let mut logdet = 0.0;
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[(i, c)].abs().total_cmp(&a[(j, c)].abs()))
            .unwrap();
        for j in 0..n {
            let t = a[(c, j)];
            a[(c, j)] = a[(p, j)];
            a[(p, j)] = t;
            let t = inv[(c, j)];
            inv[(c, j)] = inv[(p, j)];
            inv[(p, j)] = t;
        }
        let piv = a[(c, c)];
        logdet += piv.abs().ln();
        for j in 0..n {
            a[(c, j)] /= piv;
            inv[(c, j)] /= piv;
        }
        for i in 0..n {
            if i != c {
                let f = a[(i, c)];
                for j in 0..n {
                    a[(i, j)] -= f * a[(c, j)];
                    inv[(i, j)] -= f * inv[(c, j)];
                }
            }
        }
    }
    (inv, logdet)
}
