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

/// Where the tests and `cargo xtask paper page` look for Chromium (Debian's package).
pub const CHROMIUM: &str = "/usr/bin/chromium";

/// Runs Chromium headless on `file` in a 1280 × 900 window ([`run_chromium_at`]).
pub fn run_chromium(
    chromium: &Path,
    file: &Path,
    profile: &Path,
) -> Result<(String, String), String> {
    run_chromium_at(chromium, file, profile, 1280)
}

/// Runs Chromium headless on `file` in a window `width` × 900 px with a fresh profile in
/// `profile` (created), lets the page play for 1.5 s of virtual time and returns (the DOM after
/// it, Chromium's stderr log). Flags: no sandbox, no GPU, no background networking, component
/// updates, sync or first-run tasks, so that it runs in a container without network.
pub fn run_chromium_at(
    chromium: &Path,
    file: &Path,
    profile: &Path,
    width: u32,
) -> Result<(String, String), String> {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};
    std::fs::create_dir_all(profile).map_err(|e| format!("creating {}: {e}", profile.display()))?;
    let mut child = Command::new(chromium)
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
        .arg(format!("--window-size={width},900"))
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("file://{}", file.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("starting {}: {e}", chromium.display()))?;
    let stdout = child.stdout.take().ok_or("no stdout of chromium")?;
    let stderr = child.stderr.take().ok_or("no stderr of chromium")?;
    let out = std::thread::spawn(move || std::io::read_to_string(stdout).unwrap_or_default());
    let err = std::thread::spawn(move || std::io::read_to_string(stderr).unwrap_or_default());
    let t0 = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) => {}
            Err(e) => return Err(format!("waiting for chromium: {e}")),
        }
        if t0.elapsed() > Duration::from_secs(90) {
            let _ = child.kill();
            let _ = child.wait();
            return Err("chromium did not finish within 90 s".into());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let dom = out.join().map_err(|_| "reading chromium's output failed")?;
    let log = err.join().map_err(|_| "reading chromium's log failed")?;
    Ok((dom, log))
}

/// The page's self-check result (see the module docs), read from the DOM Chromium dumped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SelfTest {
    /// Console lines in Chromium's log (the page logs nothing itself).
    pub console: Vec<String>,
    /// Errors the page caught (window errors, console.error).
    pub errors: Vec<String>,
    /// Number of canvases.
    pub canvases: u64,
    /// Bone-coloured pixels of every canvas.
    pub inked: Vec<u64>,
    /// Pixels of every canvas that changed during playback.
    pub changed: Vec<u64>,
    /// Animation frames played.
    pub ticks: u64,
    /// Window width the page saw (CSS px).
    pub width: u64,
    /// How far the page is wider than the window (≤ 0: no sideways scroll).
    pub overflow: i64,
    /// Panels in each row, top to bottom.
    pub rows: Vec<u64>,
    /// Whether the self-test line is shown.
    pub visible: bool,
}

impl SelfTest {
    /// Reads the `SELFTEST {json}` line from the DOM and the console lines from the log.
    pub fn parse(dom: &str, log: &str) -> Result<SelfTest, String> {
        let line = dom
            .lines()
            .find_map(|l| l.split("SELFTEST ").nth(1))
            .ok_or("no self-test result in the page")?;
        let json = line.split("</pre>").next().unwrap_or_default();
        if json.starts_with("pending") {
            return Err("the self-test did not run".into());
        }
        let v: serde_json::Value =
            serde_json::from_str(json).map_err(|e| format!("self-test result: {e}"))?;
        let nums = |k: &str| -> Vec<u64> {
            v[k].as_array()
                .map(|a| a.iter().filter_map(serde_json::Value::as_u64).collect())
                .unwrap_or_default()
        };
        Ok(SelfTest {
            console: log
                .lines()
                .filter(|l| l.contains(":CONSOLE"))
                .map(String::from)
                .collect(),
            errors: v["errors"]
                .as_array()
                .map(|a| a.iter().map(|e| e.to_string()).collect())
                .unwrap_or_default(),
            canvases: v["canvases"].as_u64().unwrap_or(0),
            inked: nums("inked"),
            changed: nums("changed"),
            ticks: v["ticks"].as_u64().unwrap_or(0),
            width: v["width"].as_u64().unwrap_or(0),
            overflow: v["overflow"].as_i64().unwrap_or(0),
            rows: nums("rows"),
            visible: v["visible"].as_bool().unwrap_or(false),
        })
    }

    /// What is wrong, for a page that should show `canvases` moving figures (empty: all well):
    /// console output, page errors, a wrong canvas count, a canvas with at most 200 bone
    /// pixels (blank) or at most 50 changed pixels (not moving), fewer than 10 ticks.
    pub fn problems(&self, canvases: u64) -> Vec<String> {
        let mut p = Vec::new();
        if !self.console.is_empty() {
            p.push(format!("console output: {:?}", self.console));
        }
        if !self.errors.is_empty() {
            p.push(format!("page errors: {:?}", self.errors));
        }
        if self.canvases != canvases {
            p.push(format!("{} canvases, expected {canvases}", self.canvases));
        }
        for (i, n) in self.inked.iter().enumerate() {
            if *n <= 200 {
                p.push(format!("canvas {i} is blank ({n} pixels)"));
            }
        }
        for (i, n) in self.changed.iter().enumerate() {
            if *n <= 50 {
                p.push(format!("canvas {i} did not move ({n} pixels changed)"));
            }
        }
        if self.ticks < 10 {
            p.push(format!("playback did not advance ({} ticks)", self.ticks));
        }
        if self.overflow > 0 {
            p.push(format!(
                "the page scrolls sideways by {} px at {} px",
                self.overflow, self.width
            ));
        }
        if self.rows.len() > 1 && self.rows.contains(&1) {
            p.push(format!(
                "a panel alone in a row at {} px (rows {:?})",
                self.width, self.rows
            ));
        }
        if self.visible {
            p.push("the self-test line is visible".into());
        }
        p
    }
}

/// Checks a written page in headless Chromium ([`CHROMIUM`]); `Ok` with a one-line summary if
/// it shows its canvases moving without errors, `Err` naming the problems (or that Chromium
/// is not installed).
pub fn check_in_chromium(file: &Path) -> Result<String, String> {
    let chromium = Path::new(CHROMIUM);
    if !chromium.exists() {
        return Err(format!("{CHROMIUM} is not installed"));
    }
    let html = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let expected = html.matches("\"frames\":").count() as u64;
    let profile = std::env::temp_dir().join(format!("xtask-chromium-{}", std::process::id()));
    let file = file
        .canonicalize()
        .map_err(|e| format!("{}: {e}", file.display()))?;
    let result = run_chromium(chromium, &file, &profile);
    std::fs::remove_dir_all(&profile).ok();
    let (dom, log) = result?;
    let st = SelfTest::parse(&dom, &log)?;
    let problems = st.problems(expected);
    if problems.is_empty() {
        Ok(format!(
            "passed: {} canvases, no console output or page errors, {} animation ticks in 1.5 s, \
             bone pixels per canvas {:?}, changed during playback {:?}",
            st.canvases, st.ticks, st.inked, st.changed
        ))
    } else {
        Err(format!("FAILED: {}", problems.join("; ")))
    }
}

/// The page template (`assets/page.html`): `__TITLE__`, `__DESCRIPTION__` and `__DATA__` are
/// replaced.
const TEMPLATE: &str = include_str!("../assets/page.html");

#[cfg(test)]
mod tests {
    use super::*;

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
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("motions.html");
        page().write(&file).unwrap();
        // A narrow and a wide window: no sideways scroll, balanced rows (at 1400 px the six
        // panels used to wrap with the sixth alone), the self-test line hidden.
        let mut results = Vec::new();
        for width in [600, 1400] {
            let (dom, log) =
                run_chromium_at(Path::new(CHROMIUM), &file, &dir.join("profile"), width).unwrap();
            results.push((width, SelfTest::parse(&dom, &log).unwrap()));
        }
        std::fs::remove_dir_all(&dir).ok();
        for (width, st) in &results {
            assert_eq!(st.width, *width as u64);
            assert!(
                st.overflow <= 0,
                "{width} px: scrolls sideways by {}",
                st.overflow
            );
            assert_eq!(st.rows.iter().sum::<u64>(), 6, "{width} px: {:?}", st.rows);
            assert!(
                st.rows.len() == 1 || st.rows.iter().all(|&r| r == st.rows[0]),
                "{width} px: unbalanced rows {:?}",
                st.rows
            );
            assert!(!st.visible, "{width} px: the self-test line is visible");
        }
        assert_eq!(results[1].1.rows, [6]);
        let st = results.swap_remove(0).1;
        // The page logs nothing itself, so any console line is an error or a warning.
        assert!(st.console.is_empty(), "console output: {:#?}", st.console);
        assert!(st.errors.is_empty(), "page errors: {:?}", st.errors);
        assert_eq!(st.canvases, 6);
        for (i, n) in st.inked.iter().enumerate() {
            // A stick figure of 8 bones 3 px wide covers well over 200 pixels.
            assert!(*n > 200, "canvas {i} is blank: {n} pixels");
        }
        for (i, n) in st.changed.iter().enumerate() {
            assert!(*n > 50, "canvas {i} did not move: {n} pixels changed");
        }
        assert!(st.ticks >= 10, "playback did not advance: {}", st.ticks);
        assert!(st.problems(6).is_empty());
    }

    #[test]
    fn self_test_results_are_parsed_and_judged() {
        let dom = "<html><pre id=\"selftest\">SELFTEST {\"errors\":[],\"canvases\":2,\
                   \"inked\":[900,0],\"changed\":[300,0],\"ticks\":30,\"width\":600,\
                   \"overflow\":12,\"rows\":[1,1],\"visible\":true}</pre></html>";
        let st = SelfTest::parse(dom, "[1:2:INFO:CONSOLE(3)] \"x\"\nother").unwrap();
        assert_eq!(st.inked, vec![900, 0]);
        assert_eq!(st.console.len(), 1);
        let p = st.problems(2);
        assert!(p.iter().any(|m| m.contains("canvas 1 is blank")), "{p:?}");
        assert!(p.iter().any(|m| m.contains("console")), "{p:?}");
        assert!(p.iter().any(|m| m.contains("sideways by 12")), "{p:?}");
        assert!(p.iter().any(|m| m.contains("alone in a row")), "{p:?}");
        assert!(p.iter().any(|m| m.contains("visible")), "{p:?}");
        assert!(SelfTest::parse("<pre>SELFTEST pending</pre>", "").is_err());
        assert!(SelfTest::parse("<html></html>", "").is_err());
    }
}
