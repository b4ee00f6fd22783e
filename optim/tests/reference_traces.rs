//! `minimize` and `scg` against reference runs of the originals: Rasmussen's `minimize.m`
//! and Netlab's `scg.m` under GNU Octave 7.3 (`tests/reference/`, provenance in
//! `tests/reference/PROVENANCE.md`, the script that made them in
//! `tests/reference/generate_traces.m`).
//!
//! Every call the original made of the objective was logged (the point and f there). Ours
//! must make the same calls, at the same points, in the same order, to 1e-10 relative, end
//! with the same counters, and log the same values per iteration. A changed step constant
//! (INT, EXT, RATIO, σ₀, λ's factors) or step formula separates the sequences within a few
//! calls; a threshold (SIG, RHO, the ratios 0.25 and 0.75, λ's bounds) only as far as some
//! decision in these runs comes near it: `PROVENANCE.md` lists how tightly each is pinned.
//! The objectives are written here and in the script with the same operations in the same
//! order, so both sides evaluate them to the same bits. (The GP likelihood and the rippled
//! bowl call `exp`, `ln`, `cos`, `sin`; the reference used glibc's, as Rust does on Linux with
//! glibc, so those runs are compared only there.)
//!
//! Three runs separate on purpose, and the tests assert where and why: ours stops at an
//! exactly zero gradient, and backs off from a NaN trial point where the originals do not
//! (see [`Expect`] and `PROVENANCE.md`).

mod common;

use common::{chained_rosenbrock, gradient_error, huber_with_nan, rosenbrock};
use gp_optim::{MinimizeOptions, Progress, Report, ScgOptions, StopReason, minimize, scg};

/// The tolerance of every comparison, relative to the larger magnitude of the two values.
const TOL: f64 = 1e-10;

/// |a − b| / max(|a|, |b|), and 0 when both are 0.
fn rel_dev(a: f64, b: f64) -> f64 {
    let scale = a.abs().max(b.abs());
    if scale == 0.0 {
        0.0
    } else {
        (a - b).abs() / scale
    }
}

// ---- the GP problem -------------------------------------------------------------------------

const N: usize = 8;
const GP_X: [f64; N] = [-2.1, -1.3, -0.6, 0.1, 0.8, 1.4, 2.2, 2.9];
const GP_Y: [f64; N] = [-0.86, -0.97, -0.52, 0.13, 0.69, 1.01, 0.78, 0.21];

/// (L Lᵀ) v = b by forward then backward substitution.
fn chol_solve(l: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
    let (mut z, mut v) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * z[k];
        }
        z[i] = s / l[i][i];
    }
    for i in (0..N).rev() {
        let mut s = z[i];
        for k in i + 1..N {
            s -= l[k][i] * v[k];
        }
        v[i] = s / l[i][i];
    }
    v
}

/// Negative log marginal likelihood of a zero-mean GP on eight fixed points, kernel
/// σf² exp(−(a − b)²/(2ℓ²)) + σn² δ, in t = (ln ℓ, ln σf, ln σn):
/// ½ yᵀK⁻¹y + Σ ln Lᵢᵢ + (n/2) ln 2π, gradient −½ Σᵢⱼ (ααᵀ − K⁻¹)ᵢⱼ ∂Kᵢⱼ/∂t.
/// Written as `gp_nlml` in generate_traces.m, operation for operation.
#[allow(clippy::needless_range_loop)] // index loops, as in the Octave twin
fn gp_nlml(t: &[f64], g: &mut [f64]) -> f64 {
    let ell2 = (2.0 * t[0]).exp();
    let sf2 = (2.0 * t[1]).exp();
    let sn2 = (2.0 * t[2]).exp();
    let (mut k, mut q, mut e) = ([[0.0; N]; N], [[0.0; N]; N], [[0.0; N]; N]);
    for i in 0..N {
        for j in 0..N {
            let r = GP_X[i] - GP_X[j];
            q[i][j] = r * r / ell2;
            e[i][j] = sf2 * (-0.5 * q[i][j]).exp();
            k[i][j] = e[i][j];
        }
        k[i][i] += sn2;
    }
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let mut s = k[j][j];
        for c in 0..j {
            s -= l[j][c] * l[j][c];
        }
        l[j][j] = s.sqrt();
        for i in j + 1..N {
            let mut s = k[i][j];
            for c in 0..j {
                s -= l[i][c] * l[j][c];
            }
            l[i][j] = s / l[j][j];
        }
    }
    let a = chol_solve(&l, &GP_Y);
    let mut f = 0.0;
    for i in 0..N {
        f += GP_Y[i] * a[i];
    }
    f *= 0.5;
    for (i, row) in l.iter().enumerate() {
        f += row[i].ln();
    }
    f += 0.5 * N as f64 * (2.0 * std::f64::consts::PI).ln();
    let mut kinv = [[0.0; N]; N];
    for c in 0..N {
        let mut unit = [0.0; N];
        unit[c] = 1.0;
        let col = chol_solve(&l, &unit);
        for i in 0..N {
            kinv[i][c] = col[i];
        }
    }
    let (mut g1, mut g2, mut g3) = (0.0, 0.0, 0.0);
    for i in 0..N {
        for j in 0..N {
            let w = a[i] * a[j] - kinv[i][j];
            g1 += w * (e[i][j] * q[i][j]);
            g2 += w * (2.0 * e[i][j]);
        }
        g3 += (a[i] * a[i] - kinv[i][i]) * (2.0 * sn2);
    }
    g[0] = -0.5 * g1;
    g[1] = -0.5 * g2;
    g[2] = -0.5 * g3;
    f
}

#[test]
fn gp_problem_gradient_matches_finite_differences() {
    for t in [[-0.5, 0.3, -1.8], [0.24, -0.41, -3.97], [1.0, 0.5, -0.5]] {
        let err = gradient_error(&mut gp_nlml, &t);
        assert!(err < 1e-6, "at {t:?}: {err}");
    }
}

/// Σᵢ xᵢ² + 3 (1 − cos 3xᵢ): a bowl with ripples, where line searches land beyond the
/// sufficient-decrease line often. Written as `wavy` in generate_traces.m.
fn wavy(x: &[f64], g: &mut [f64]) -> f64 {
    let mut f = 0.0;
    for i in 0..x.len() {
        let c = (3.0 * x[i]).cos();
        f += x[i] * x[i] + 3.0 * (1.0 - c);
        g[i] = 2.0 * x[i] + 9.0 * (3.0 * x[i]).sin();
    }
    f
}

fn objective(problem: &str) -> fn(&[f64], &mut [f64]) -> f64 {
    match problem {
        "rosenbrock" => rosenbrock,
        "chained_rosenbrock" => chained_rosenbrock,
        "huber_with_nan" => huber_with_nan,
        "wavy" => wavy,
        "gp" => gp_nlml,
        other => panic!("unknown problem {other}"),
    }
}

// ---- reading the reference files ------------------------------------------------------------

fn reference_file(name: &str) -> String {
    let path = format!("{}/tests/reference/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn parse(s: &str, what: &str) -> f64 {
    s.parse()
        .unwrap_or_else(|_| panic!("{what}: not a number: {s:?}"))
}

fn numbers(s: &str, what: &str) -> Vec<f64> {
    s.split(' ').map(|v| parse(v, what)).collect()
}

/// One line of runs.csv: a run's settings and the counters the original returned.
struct Run {
    name: String,
    optimiser: String,
    problem: String,
    x0: Vec<f64>,
    /// minimize.m's `length` or scg.m's `options(14)`.
    length: f64,
    reduction: f64,
    tol_x: f64,
    tol_f: f64,
    /// minimize.m's returned `i`.
    counter: usize,
    /// scg.m's `options(10)` and `options(11)`.
    fevals: usize,
    gevals: usize,
    calls: usize,
    final_x: Vec<f64>,
}

fn run(name: &str) -> Run {
    let text = reference_file("runs.csv");
    let line = text
        .lines()
        .find(|l| l.split(',').next() == Some(name))
        .unwrap_or_else(|| panic!("runs.csv has no run {name}"));
    let c: Vec<&str> = line.split(',').collect();
    assert_eq!(c.len(), 14, "runs.csv, run {name}: {} fields", c.len());
    let opt = |s: &str, what| {
        if s.is_empty() {
            f64::NAN
        } else {
            parse(s, what)
        }
    };
    let count = |s: &str| if s.is_empty() { 0 } else { s.parse().unwrap() };
    Run {
        name: c[0].to_string(),
        optimiser: c[1].to_string(),
        problem: c[2].to_string(),
        x0: numbers(c[3], "x0"),
        length: parse(c[4], "length"),
        reduction: opt(c[5], "reduction"),
        tol_x: opt(c[6], "tol_x"),
        tol_f: opt(c[7], "tol_f"),
        counter: count(c[8]),
        fevals: count(c[9]),
        gevals: count(c[10]),
        calls: count(c[11]),
        final_x: numbers(c[13], "final_x"),
    }
}

/// One call of the objective by the original: which call (`fg` for minimize.m, `f` or `g`
/// for scg.m), f at the point, the point.
struct Call {
    kind: String,
    f: f64,
    x: Vec<f64>,
}

fn calls(name: &str) -> Vec<Call> {
    reference_file(&format!("{name}.evals.csv"))
        .lines()
        .skip(1)
        .map(|l| {
            let mut c = l.split(',');
            let kind = c.next().unwrap().to_string();
            let f = parse(c.next().unwrap(), "f");
            let x = c.map(|v| parse(v, "x")).collect();
            Call { kind, f, x }
        })
        .collect()
}

/// The rows of a trace file, as numbers.
fn trace_rows(name: &str) -> Vec<Vec<f64>> {
    reference_file(&format!("{name}.trace.csv"))
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| parse(v, "trace")).collect())
        .collect()
}

// ---- running ours with a log of every evaluation ---------------------------------------------

/// A point and f there.
type Point = (Vec<f64>, f64);

/// Ours on a run's problem and settings.
struct Ours {
    report: Report,
    /// Every evaluation, in order.
    evals: Vec<Point>,
    /// After every iteration: (iteration, evaluations so far, the current point).
    progress: Vec<(usize, usize, Vec<f64>)>,
}

fn run_ours(run: &Run) -> Ours {
    let f = objective(&run.problem);
    let mut evals = Vec::new();
    let mut progress = Vec::new();
    let mut logged = |x: &[f64], g: &mut [f64]| {
        let v = f(x, g);
        evals.push((x.to_vec(), v));
        v
    };
    let mut observer = |p: &Progress<'_>| {
        progress.push((p.iteration, p.evaluations, p.x.to_vec()));
        gp_optim::Control::Continue
    };
    let report = match run.optimiser.as_str() {
        "minimize" => {
            let opts =
                MinimizeOptions::from_length(run.length as i64).with_reduction(run.reduction);
            minimize(&mut logged, &run.x0, &opts, &mut observer)
        }
        "scg" => {
            let opts = ScgOptions {
                max_iterations: run.length as usize,
                tol_x: run.tol_x,
                tol_f: run.tol_f,
                convergence: None,
            };
            scg(&mut logged, &run.x0, &opts, &mut observer)
        }
        other => panic!("unknown optimiser {other}"),
    }
    .unwrap();
    Ours {
        report,
        evals,
        progress,
    }
}

/// The original's calls as evaluations in our sense, and how many calls were merged.
///
/// minimize.m asks for f and ∇f together, as ours does: one call, one evaluation. scg.m asks
/// for them by separate calls: f and ∇f at x0, ∇f at each curvature probe x + σd, f at each
/// trial x + αd, and ∇f there once the step is accepted (unless the run ends on it). Ours
/// evaluates both at once, so each ∇f call that repeats the preceding f call's point is merged
/// into it.
fn reference_points(run: &Run) -> (Vec<Point>, usize) {
    let calls = calls(&run.name);
    assert_eq!(calls.len(), run.calls, "{}: calls", run.name);
    let mut points = Vec::new();
    let mut merged = 0;
    for (k, c) in calls.iter().enumerate() {
        match (run.optimiser.as_str(), c.kind.as_str()) {
            ("minimize", "fg") | ("scg", "f") => points.push((c.x.clone(), c.f)),
            ("scg", "g") if k > 0 && calls[k - 1].kind == "f" && calls[k - 1].x == c.x => {
                merged += 1;
            }
            ("scg", "g") => points.push((c.x.clone(), c.f)),
            (o, kind) => panic!("{}: call {kind} from {o}", run.name),
        }
    }
    (points, merged)
}

/// The largest relative deviation between two evaluations, over f and the coordinates; two
/// NaN values of f agree.
fn eval_dev(a: &Point, b: &Point) -> f64 {
    let df = if a.1.is_nan() && b.1.is_nan() {
        0.0
    } else {
        rel_dev(a.1, b.1)
    };
    a.0.iter()
        .zip(&b.0)
        .map(|(u, v)| rel_dev(*u, *v))
        .fold(df, f64::max)
}

/// How many leading evaluations agree to [`TOL`], and the largest deviation among them.
fn agreement(ours: &[Point], reference: &[Point]) -> (usize, f64) {
    let mut worst: f64 = 0.0;
    for (k, (a, b)) in ours.iter().zip(reference).enumerate() {
        let dev = eval_dev(a, b);
        if dev.is_nan() || dev > TOL {
            return (k, worst);
        }
        worst = worst.max(dev);
    }
    (ours.len().min(reference.len()), worst)
}

/// Where `q` lies on the line from `c` through `p`: t with q ≈ c + t (p − c).
fn position_on_line(c: &[f64], p: &[f64], q: &[f64]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for ((ci, pi), qi) in c.iter().zip(p).zip(q) {
        num += (qi - ci) * (pi - ci);
        den += (pi - ci) * (pi - ci);
    }
    num / den
}

/// What a run shows.
enum Expect {
    /// Every evaluation, the counters, the per-iteration values and the final point agree,
    /// and ours stops for this reason.
    Same(StopReason),
    /// The runs agree through the first trial point where f is not finite and separate
    /// there, by design: ours backs off along the line, to `c + t (p − c)` with t in
    /// `ours_t` (c the current point, p the rejected one); the original's next point has
    /// t = `reference_t`.
    SeparateAtNonFinite {
        ours_t: (f64, f64),
        reference_t: f64,
    },
    /// The runs agree until ∇f is exactly zero at an accepted point; ours stops there
    /// ([`StopReason::ZeroGradient`], by design) while the original goes on evaluating
    /// that same point until its line searches fail.
    OursStopsAtZeroGradient,
}

fn check(name: &str, expect: Expect) {
    let run = run(name);
    let ours = run_ours(&run);
    let (reference, merged) = reference_points(&run);
    let (agree, worst) = agreement(&ours.evals, &reference);
    let separation = |k: usize| {
        format!(
            "{name}: evaluation {k} separates: ours {:?}, reference {:?}",
            ours.evals.get(k),
            reference.get(k)
        )
    };
    let deviation_of_x = || {
        ours.report
            .x
            .iter()
            .zip(&run.final_x)
            .map(|(a, b)| rel_dev(*a, *b))
            .fold(0.0, f64::max)
    };
    let mut summary = format!(
        "{name}: {} evaluations (reference {}), the first {agree} agree, max relative \
         deviation {worst:e}",
        ours.evals.len(),
        reference.len()
    );
    match expect {
        Expect::Same(stop) => {
            assert!(
                agree == ours.evals.len() && agree == reference.len(),
                "{}",
                separation(agree)
            );
            assert_eq!(ours.report.stop, stop, "{name}: stop reason");
            if run.optimiser == "minimize" {
                // minimize.m's returned run-length counter: line searches or evaluations.
                let counter = if run.length < 0.0 {
                    ours.report.evaluations
                } else {
                    ours.report.iterations
                };
                assert_eq!(counter, run.counter, "{name}: run-length counter");
            } else {
                assert_eq!(ours.report.evaluations, run.fevals + run.gevals - merged);
            }
            // minimize.m returns its current point, scg.m too; ours the best point
            // evaluated, which is the same point in these runs.
            let dev_x = deviation_of_x();
            assert!(dev_x <= TOL, "{name}: final point {:?}", ours.report.x);
            summary += &format!(", final point {dev_x:e}");
        }
        Expect::SeparateAtNonFinite {
            ours_t,
            reference_t,
        } => {
            let k = reference
                .iter()
                .position(|p| !p.1.is_finite())
                .unwrap_or_else(|| panic!("{name}: the reference has no non-finite value"));
            assert_eq!(agree, k + 1, "{}", separation(agree));
            let current = ours
                .progress
                .iter()
                .rev()
                .find(|p| p.1 <= k)
                .map_or(&run.x0, |p| &p.2);
            let t_ours = position_on_line(current, &ours.evals[k].0, &ours.evals[k + 1].0);
            let t_ref = position_on_line(current, &reference[k].0, &reference[k + 1].0);
            assert!(
                ours_t.0 <= t_ours && t_ours <= ours_t.1,
                "{name}: ours goes on at t = {t_ours}"
            );
            assert!(
                (t_ref - reference_t).abs() <= 1e-9 * reference_t,
                "{name}: the reference goes on at t = {t_ref}"
            );
            summary += &format!(
                "; f not finite at evaluation {k}: then ours at t = {t_ours}, the reference at \
                 t = {t_ref}; ours ends at f = {:e} after {} evaluations",
                ours.report.value, ours.report.evaluations
            );
        }
        Expect::OursStopsAtZeroGradient => {
            assert!(agree == ours.evals.len(), "{}", separation(agree));
            assert!(ours.evals.len() < reference.len());
            assert_eq!(ours.report.stop, StopReason::ZeroGradient);
            let mut g = vec![f64::NAN; run.x0.len()];
            objective(&run.problem)(&ours.report.x, &mut g);
            assert!(g.iter().all(|&gi| gi == 0.0), "{name}: ∇f = {g:?}");
            for p in &reference[agree..] {
                assert_eq!(p.0, ours.report.x, "{name}: the reference moves on");
                assert_eq!(p.1, ours.report.value);
            }
            summary += &format!(
                "; ∇f = 0 at evaluation {}: ours stops, the reference evaluates that point {} \
                 times more",
                agree - 1,
                reference.len() - agree
            );
        }
    }
    let trace_dev = if run.optimiser == "minimize" {
        check_minimize_trace(&run, &ours, agree)
    } else {
        check_scg_trace(&run, &ours, agree)
    };
    println!("{summary}; per-iteration values {trace_dev:e}");
}

/// minimize.m's `fX` logs the value after each *successful* line search (its progress line
/// gives the run-length counter at that moment); our [`Report::trace`] logs the value after
/// *every* line search, a failed one included (the best value that search saw, where the next
/// one starts along steepest descent), so that the trace has one entry per iteration for both
/// optimisers. Checks, over the iterations whose evaluations all agree, that our trace is
/// `fX` with exactly one entry added per failed line search. Returns the largest deviation.
fn check_minimize_trace(run: &Run, ours: &Ours, agree: usize) -> f64 {
    let name = &run.name;
    let fx = trace_rows(name);
    assert_eq!(ours.report.trace[0], fx[0][2]);
    let mut worst: f64 = 0.0;
    let mut successes = fx[1..].iter().peekable();
    let mut failed = 0;
    let mut before = 1;
    for (&(iteration, evaluations, _), &value) in ours.progress.iter().zip(&ours.report.trace[1..])
    {
        if evaluations > agree {
            return worst;
        }
        let counter = if run.length < 0.0 {
            evaluations
        } else {
            iteration
        };
        match successes.peek() {
            Some(row) if row[1] as usize == counter => {
                let dev = rel_dev(value, row[2]);
                assert!(
                    dev <= TOL,
                    "{name}: fX({}) = {:e}, ours {value:e}",
                    row[0],
                    row[2]
                );
                worst = worst.max(dev);
                successes.next();
            }
            _ => {
                // Not in fX: this line search failed in the original too (its evaluations
                // agree). Ours logs the best value that search saw.
                failed += 1;
                let best = ours.evals[before..evaluations]
                    .iter()
                    .map(|e| e.1)
                    .fold(ours.report.trace[iteration - 1], f64::min);
                assert_eq!(
                    value, best,
                    "{name}: entry {iteration}, after a failed search"
                );
            }
        }
        before = evaluations;
    }
    if agree == ours.evals.len() && agree == run.calls {
        assert!(
            successes.next().is_none(),
            "{name}: fX has entries ours lacks"
        );
        assert_eq!(ours.report.trace.len(), fx.len() + failed);
    }
    worst
}

/// scg.m's `flog(j)` is the value after iteration j; our trace has f(x0) before it. Checks
/// the iterations whose evaluations all agree. Returns the largest deviation.
fn check_scg_trace(run: &Run, ours: &Ours, agree: usize) -> f64 {
    let flog = trace_rows(&run.name);
    let mut worst: f64 = 0.0;
    for ((&(_, evaluations, _), value), row) in
        ours.progress.iter().zip(&ours.report.trace[1..]).zip(&flog)
    {
        if evaluations > agree {
            return worst;
        }
        let dev = rel_dev(*value, row[1]);
        assert!(
            dev <= TOL,
            "{}: flog({}) = {:e}, ours {value:e}",
            run.name,
            row[0],
            row[1]
        );
        worst = worst.max(dev);
    }
    if agree == ours.evals.len() && agree == run.calls {
        assert_eq!(
            ours.report.iterations,
            flog.len(),
            "{}: iterations",
            run.name
        );
    }
    worst
}

// ---- the runs -------------------------------------------------------------------------------

#[test]
fn minimize_follows_minimize_m_on_rosenbrock_by_line_searches() {
    check(
        "minimize_rosenbrock_ls100",
        Expect::Same(StopReason::LineSearchFailed),
    );
}

#[test]
fn minimize_follows_minimize_m_on_rosenbrock_by_evaluations_with_reduction() {
    check(
        "minimize_rosenbrock_ev80_red0.5",
        Expect::Same(StopReason::MaxEvaluations),
    );
}

#[test]
fn minimize_follows_minimize_m_on_chained_rosenbrock_6d() {
    check(
        "minimize_chained6_ls60",
        Expect::Same(StopReason::MaxIterations),
    );
}

#[test]
#[cfg_attr(
    not(all(target_os = "linux", target_env = "gnu")),
    ignore = "the reference evaluated exp, log, cos and sin with glibc"
)]
fn minimize_follows_minimize_m_on_a_rippled_bowl() {
    check(
        "minimize_wavy_ls30_red100",
        Expect::Same(StopReason::LineSearchFailed),
    );
}

#[test]
#[cfg_attr(
    not(all(target_os = "linux", target_env = "gnu")),
    ignore = "the reference evaluated exp, log, cos and sin with glibc"
)]
fn minimize_follows_minimize_m_on_gp_likelihood_by_line_searches() {
    check(
        "minimize_gp_ls40",
        Expect::Same(StopReason::LineSearchFailed),
    );
}

#[test]
#[cfg_attr(
    not(all(target_os = "linux", target_env = "gnu")),
    ignore = "the reference evaluated exp, log, cos and sin with glibc"
)]
fn minimize_follows_minimize_m_on_gp_likelihood_by_evaluations_with_reduction() {
    check(
        "minimize_gp_ev60_red2",
        Expect::Same(StopReason::MaxEvaluations),
    );
}

/// With a first step of `red` = 100 Rosenbrock is solved exactly: ∇f(1, 1) = 0. From there
/// minimize.m's direction is s = 0 and it evaluates X + x3·0 = X until two line searches have
/// failed; ours stops at once.
#[test]
fn minimize_stops_where_minimize_m_finds_an_exactly_zero_gradient() {
    check(
        "minimize_rosenbrock_ls40_red100",
        Expect::OursStopsAtZeroGradient,
    );
}

/// f is NaN where x₁ > 2. minimize.m means to bisect the step when f is not finite while
/// extrapolating, but its guard, `error('')`, does nothing (an empty message raises no error
/// in Octave or MATLAB): it takes the NaN as a success and extrapolates on, three times
/// farther. Ours bisects (t = ½), as minimize.m's comments describe.
#[test]
fn minimize_backs_off_from_nan_where_minimize_m_extrapolates_on() {
    check(
        "minimize_huber_nan_ls30",
        Expect::SeparateAtNonFinite {
            ours_t: (0.5 - 1e-12, 0.5 + 1e-12),
            reference_t: 3.0,
        },
    );
}

#[test]
fn scg_follows_netlab_scg_on_rosenbrock_to_netlab_tolerances() {
    check(
        "scg_rosenbrock_tol1e-4",
        Expect::Same(StopReason::Converged),
    );
}

#[test]
fn scg_follows_netlab_scg_on_rosenbrock_4d_until_the_direction_vanishes() {
    check(
        "scg_rosenbrock4_it60",
        Expect::Same(StopReason::ZeroGradient),
    );
}

/// 111 iterations: the scale λ reaches its floor 1e-15 and steps are also rejected.
#[test]
fn scg_follows_netlab_scg_on_chained_rosenbrock_6d() {
    check("scg_chained6_it150", Expect::Same(StopReason::ZeroGradient));
}

/// |d|² falls below machine epsilon before the tolerances 1e-8 are met.
#[test]
#[cfg_attr(
    not(all(target_os = "linux", target_env = "gnu")),
    ignore = "the reference evaluated exp, log, cos and sin with glibc"
)]
fn scg_follows_netlab_scg_on_gp_likelihood() {
    check("scg_gp_tol1e-8", Expect::Same(StopReason::ZeroGradient));
}

/// f is NaN where x₁ > 2. At a NaN trial scg.m's comparison ratio Δ is NaN: the step is
/// rejected but λ stays as it is (Δ < 0.25 is false), so scg.m tries the same point again
/// until its iterations run out. Ours counts the trial as Δ = −∞: λ grows fourfold and the
/// next trial is closer (0 < t < 1).
#[test]
fn scg_backs_off_from_nan_where_netlab_scg_retries_the_same_point() {
    check(
        "scg_huber_nan_it30",
        Expect::SeparateAtNonFinite {
            ours_t: (1e-3, 1.0 - 1e-3),
            reference_t: 1.0,
        },
    );
}
