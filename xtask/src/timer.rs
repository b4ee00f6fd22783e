//! Stage timing: a progress line as each stage starts and ends, and a summary of where the
//! time went.

use std::time::{Duration, Instant};

/// Wall-clock times of named stages, in the order they ran.
#[derive(Debug)]
pub struct Stages {
    start: Instant,
    done: Vec<(String, Duration)>,
    total_planned: usize,
}

impl Stages {
    /// A timer for `total_planned` top-level stages (for the `[i/n]` counter).
    pub fn new(total_planned: usize) -> Self {
        Stages {
            start: Instant::now(),
            done: Vec::new(),
            total_planned,
        }
    }

    /// Runs `f` as the stage `name`, printing a line before and after it.
    pub fn run<T>(&mut self, name: &str, f: impl FnOnce(&mut Stages) -> T) -> T {
        let index = self.done.iter().filter(|(n, _)| !n.contains('/')).count() + 1;
        eprintln!("[{index}/{}] {name} ...", self.total_planned);
        let t0 = Instant::now();
        let mut inner = Stages {
            start: t0,
            done: Vec::new(),
            total_planned: 0,
        };
        let out = f(&mut inner);
        let took = t0.elapsed();
        eprintln!(
            "[{index}/{}] {name} done in {:.1} s",
            self.total_planned,
            took.as_secs_f64()
        );
        self.done.push((name.to_string(), took));
        for (sub, d) in inner.done {
            self.done.push((format!("{name}/{sub}"), d));
        }
        out
    }

    /// Times a step inside a stage (printed indented).
    pub fn step<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        eprintln!("      {name} ...");
        let t0 = Instant::now();
        let out = f();
        let took = t0.elapsed();
        eprintln!("      {name}: {:.1} s", took.as_secs_f64());
        self.done.push((name.to_string(), took));
        out
    }

    /// Total time since the timer was made.
    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }

    /// (name, seconds) of every stage and step, in order; steps are named `stage/step`.
    pub fn entries(&self) -> Vec<(String, f64)> {
        self.done
            .iter()
            .map(|(n, d)| (n.clone(), d.as_secs_f64()))
            .collect()
    }

    /// A text table of where the time went, with each top-level stage's share of the total.
    pub fn summary(&self) -> String {
        let total = self.elapsed().as_secs_f64().max(1e-9);
        let mut out = String::from("where the time went:\n");
        for (name, secs) in self.entries() {
            let indent = if name.contains('/') { "    " } else { "  " };
            out.push_str(&format!(
                "{indent}{name:<32} {secs:>8.1} s  {:>5.1} %\n",
                100.0 * secs / total
            ));
        }
        out.push_str(&format!("  {:<32} {total:>8.1} s\n", "total"));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_recorded_under_their_stage_in_order() {
        let mut s = Stages::new(2);
        let v = s.run("a", |st| st.step("x", || 1) + st.step("y", || 2));
        s.run("b", |_| ());
        assert_eq!(v, 3);
        let names: Vec<String> = s.entries().into_iter().map(|(n, _)| n).collect();
        assert_eq!(names, ["a", "a/x", "a/y", "b"]);
        let sum: f64 = s
            .entries()
            .iter()
            .filter(|(n, _)| !n.contains('/'))
            .map(|e| e.1)
            .sum();
        assert!(sum <= s.elapsed().as_secs_f64());
        assert!(s.summary().contains("total"));
    }
}
