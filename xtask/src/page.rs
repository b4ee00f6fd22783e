//! The self-contained HTML page that plays several motions side by side as stick figures
//! (the paper's supplemental movie, reproduced).
//!
//! The page holds its data as JSON in a `<script type="application/json">` element and draws
//! with the 2-D canvas API: no network access, no external script. A self-check runs one second
//! after load and writes its result into `<pre id="selftest">` (console errors seen, and the
//! number of bone-coloured pixels of every canvas, and how many changed during playback), so a headless browser can verify it with
//! `--dump-dom`.

use std::path::Path;

use serde::Serialize;

/// One motion: a skeleton (parent of every joint) and joint world positions per frame.
#[derive(Clone, Debug, Serialize)]
pub struct StickMotion {
    /// Short name (a, b, ...).
    pub name: String,
    /// Caption under the name.
    pub title: String,
    /// Parent joint of each joint (`None` for the root).
    pub parents: Vec<Option<usize>>,
    /// Body part of each joint (index into `StickPage::part_names`), for the bone colour.
    pub part: Vec<usize>,
    /// Positions per frame: `frames[t][j] = [x, y, z]` (y up).
    pub frames: Vec<Vec<[f64; 3]>>,
}

/// The page: a title, frame rate, part names and the motions.
#[derive(Clone, Debug, Serialize)]
pub struct StickPage {
    /// Page title.
    pub title: String,
    /// A paragraph of explanation under the title (plain text).
    pub description: String,
    /// Playback rate in frames per second.
    pub fps: f64,
    /// Names of the body parts (for the legend).
    pub part_names: Vec<String>,
    /// The motions, drawn left to right.
    pub motions: Vec<StickMotion>,
}

/// Rounds to 2 decimals so that the embedded JSON stays small.
fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

impl StickPage {
    /// Checks the shapes: every frame has one position per joint, parents point backwards
    /// or are `None`, part indices name a part, values are finite.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(format!("page: frame rate {} is not positive", self.fps));
        }
        for m in &self.motions {
            let n = m.parents.len();
            if m.part.len() != n {
                return Err(format!(
                    "motion {}: {} part labels for {n} joints",
                    m.name,
                    m.part.len()
                ));
            }
            if let Some(p) = m.part.iter().find(|&&p| p >= self.part_names.len()) {
                return Err(format!("motion {}: part index {p} has no name", m.name));
            }
            for (j, p) in m.parents.iter().enumerate() {
                if matches!(p, Some(p) if *p >= n) {
                    return Err(format!(
                        "motion {}: joint {j} has parent out of range",
                        m.name
                    ));
                }
            }
            if m.frames.is_empty() {
                return Err(format!("motion {}: no frames", m.name));
            }
            for (t, f) in m.frames.iter().enumerate() {
                if f.len() != n {
                    return Err(format!(
                        "motion {} frame {t}: {} joints, expected {n}",
                        m.name,
                        f.len()
                    ));
                }
                if f.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(format!("motion {} frame {t}: non-finite position", m.name));
                }
            }
        }
        Ok(())
    }

    /// The HTML text.
    pub fn to_html(&self) -> Result<String, String> {
        self.validate()?;
        let mut rounded = self.clone();
        for m in &mut rounded.motions {
            for f in &mut m.frames {
                for p in f.iter_mut() {
                    *p = p.map(round2);
                }
            }
        }
        let json = serde_json::to_string(&rounded).map_err(|e| format!("page JSON: {e}"))?;
        // `</` must not appear inside the script element.
        let json = json.replace("</", "<\\/");
        Ok(TEMPLATE
            .replace("__TITLE__", &escape_html(&self.title))
            .replace("__DESCRIPTION__", &escape_html(&self.description))
            .replace("__DATA__", &json))
    }

    /// Writes the page to `path`.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let html = self.to_html()?;
        std::fs::write(path, html).map_err(|e| format!("writing {}: {e}", path.display()))
    }
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The page template (`assets/page.html`): `__TITLE__`, `__DESCRIPTION__` and `__DATA__` are
/// replaced.
const TEMPLATE: &str = include_str!("../assets/page.html");

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    const CHROMIUM: &str = "/usr/bin/chromium";

    /// A small walking-like stick figure: pelvis root moving along x, two legs and two arms
    /// swinging in anti-phase, with a phase offset `shift` (radians) between arms and legs.
    fn figure(name: &str, shift: f64, frames: usize) -> StickMotion {
        // joints: 0 pelvis, 1 chest, 2 head, 3 l knee, 4 l foot, 5 r knee, 6 r foot,
        // 7 l hand, 8 r hand
        let parents = vec![
            None,
            Some(0),
            Some(1),
            Some(0),
            Some(3),
            Some(0),
            Some(5),
            Some(1),
            Some(1),
        ];
        let part = vec![1, 0, 0, 1, 1, 1, 1, 0, 0];
        let frames = (0..frames)
            .map(|t| {
                let ph = t as f64 * 0.2;
                let x = t as f64 * 0.03;
                let leg = |s: f64| [x + 0.4 * (ph + s).sin(), 0.0, 0.1];
                let arm = |s: f64| [x + 0.3 * (ph + s + shift).sin(), 1.1, 0.0];
                let knee = |s: f64| [x + 0.2 * (ph + s).sin(), 0.5, 0.05];
                vec![
                    [x, 1.0, 0.0],
                    [x, 1.5, 0.0],
                    [x, 1.8, 0.0],
                    knee(0.0),
                    leg(0.0),
                    knee(std::f64::consts::PI),
                    leg(std::f64::consts::PI),
                    arm(std::f64::consts::PI),
                    arm(0.0),
                ]
            })
            .collect();
        StickMotion {
            name: name.into(),
            title: format!("shift {shift}"),
            parents,
            part,
            frames,
        }
    }

    fn page() -> StickPage {
        StickPage {
            title: "test <page>".into(),
            description: "six figures & a check".into(),
            fps: 30.0,
            part_names: vec!["upper".into(), "lower".into()],
            motions: ["a", "b", "c", "d", "e", "f"]
                .iter()
                .enumerate()
                .map(|(i, n)| figure(n, i as f64 * 0.5, 90))
                .collect(),
        }
    }

    #[test]
    fn page_embeds_its_data_and_no_external_resource() {
        let html = page().to_html().unwrap();
        assert!(html.contains("test &lt;page&gt;"));
        let start = html.find("id=\"motion-data\">").unwrap() + "id=\"motion-data\">".len();
        let end = start + html[start..].find("</script>").unwrap();
        let v: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
        assert_eq!(v["motions"].as_array().unwrap().len(), 6);
        assert_eq!(v["motions"][0]["frames"].as_array().unwrap().len(), 90);
        for bad in ["http://", "https://", "src=", "<link", "@import"] {
            assert!(
                !html.contains(bad),
                "page refers to an external resource: {bad}"
            );
        }
    }

    #[test]
    fn malformed_motions_are_rejected() {
        let mut p = page();
        p.motions[2].frames[5].pop();
        assert!(p.to_html().unwrap_err().contains("frame 5"));
        let mut p = page();
        p.motions[0].frames[1][0][1] = f64::NAN;
        assert!(p.validate().is_err());
        let mut p = page();
        p.motions[0].parents[1] = Some(99);
        assert!(p.validate().is_err());
    }

    /// Runs Chromium headless on `file`, returns (DOM, stderr).
    fn run_chromium(file: &Path, profile: &Path) -> (String, String) {
        let mut child = Command::new(CHROMIUM)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--enable-logging=stderr",
                "--v=0",
                "--virtual-time-budget=1500",
                "--dump-dom",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("file://{}", file.display()))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start chromium");
        let stdout = child.stdout.take().unwrap();
        let stderr = child.stderr.take().unwrap();
        let out = std::thread::spawn(move || std::io::read_to_string(stdout).unwrap_or_default());
        let err = std::thread::spawn(move || std::io::read_to_string(stderr).unwrap_or_default());
        let t0 = Instant::now();
        loop {
            if child.try_wait().expect("wait for chromium").is_some() {
                break;
            }
            if t0.elapsed() > Duration::from_secs(90) {
                let _ = child.kill();
                let _ = child.wait();
                panic!("chromium did not finish within 90 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        (out.join().unwrap(), err.join().unwrap())
    }

    #[test]
    fn page_plays_in_headless_chromium_without_errors() {
        if !Path::new(CHROMIUM).exists() {
            println!(
                "SKIPPED page_plays_in_headless_chromium_without_errors: {CHROMIUM} is absent"
            );
            eprintln!(
                "SKIPPED page_plays_in_headless_chromium_without_errors: {CHROMIUM} is absent"
            );
            return;
        }
        let dir = std::env::temp_dir().join(format!("xtask-page-{}", std::process::id()));
        let profile = dir.join("profile");
        std::fs::create_dir_all(&profile).unwrap();
        let file = dir.join("motions.html");
        page().write(&file).unwrap();
        let (dom, log) = run_chromium(&file, &profile);
        std::fs::remove_dir_all(&dir).ok();

        // The page logs nothing itself, so any console line is an error or a warning.
        let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
        assert!(console.is_empty(), "console output: {console:#?}");
        let line = dom
            .lines()
            .find_map(|l| l.split("SELFTEST ").nth(1))
            .unwrap_or_else(|| panic!("no self-test result in the DOM:\n{dom}"));
        let json = line.split("</pre>").next().unwrap();
        assert!(!json.starts_with("pending"), "self-test did not run");
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        assert_eq!(
            v["errors"].as_array().unwrap().len(),
            0,
            "page errors: {}",
            v["errors"]
        );
        assert_eq!(v["canvases"], 6);
        for (i, n) in v["inked"].as_array().unwrap().iter().enumerate() {
            // A stick figure of 8 bones 3 px wide covers well over 200 pixels.
            assert!(n.as_u64().unwrap() > 200, "canvas {i} is blank: {n} pixels");
        }
        for (i, n) in v["changed"].as_array().unwrap().iter().enumerate() {
            assert!(
                n.as_u64().unwrap() > 50,
                "canvas {i} did not move: {n} pixels changed"
            );
        }
        assert!(
            v["ticks"].as_u64().unwrap() >= 10,
            "playback did not advance: {}",
            v["ticks"]
        );
    }
}
