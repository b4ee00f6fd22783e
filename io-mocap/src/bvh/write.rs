//! BVH writer (the layout Blender's importer and other viewers read).

use std::fmt::Write as _;

use super::Bvh;

/// How numbers are printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct WriteOptions {
    /// Digits after the decimal point; `None` (default) prints the shortest text that reads back
    /// as exactly the same `f64`.
    pub decimals: Option<usize>,
}

fn num(out: &mut String, v: f64, opts: &WriteOptions) {
    // `write!` into a String cannot fail.
    let _ = match opts.decimals {
        Some(d) => write!(out, "{v:.d$}"),
        None => write!(out, "{v}"),
    };
}

impl Bvh {
    /// Writes the file as BVH text: `HIERARCHY` with tab indentation, one `CHANNELS` line per
    /// joint, `End Site` blocks, then `MOTION`, `Frames:`, `Frame Time:` and one line per frame,
    /// LF line ends.
    pub fn to_bvh_string(&self, opts: &WriteOptions) -> String {
        let sk = &self.skeleton;
        let mut out = String::with_capacity(64 * sk.joints.len() + 8 * self.values.len());
        out.push_str("HIERARCHY\n");
        // Depth of each joint, and emit closing braces when leaving subtrees.
        let mut depth = vec![0usize; sk.joints.len()];
        let mut open: Vec<usize> = Vec::new();
        for (j, joint) in sk.joints.iter().enumerate() {
            while let Some(&top) = open.last() {
                if Some(top) == joint.parent {
                    break;
                }
                open.pop();
                close(&mut out, sk, top, depth[top], opts);
            }
            let d = open.len();
            depth[j] = d;
            let ind = "\t".repeat(d);
            let kw = if joint.parent.is_none() {
                "ROOT"
            } else {
                "JOINT"
            };
            let _ = writeln!(out, "{ind}{kw} {}", joint.name);
            let _ = writeln!(out, "{ind}{{");
            let _ = write!(out, "{ind}\tOFFSET");
            for &o in &joint.offset {
                out.push(' ');
                num(&mut out, o, opts);
            }
            out.push('\n');
            let _ = write!(out, "{ind}\tCHANNELS {}", joint.channels.len());
            for c in &joint.channels {
                out.push(' ');
                out.push_str(c.name());
            }
            out.push('\n');
            open.push(j);
        }
        while let Some(top) = open.pop() {
            close(&mut out, sk, top, depth[top], opts);
        }
        let _ = writeln!(out, "MOTION\nFrames: {}", self.frames);
        out.push_str("Frame Time: ");
        num(&mut out, self.frame_time, &WriteOptions::default());
        out.push('\n');
        let c = sk.channel_count();
        if c > 0 {
            for frame in self.values.chunks(c) {
                for (i, &v) in frame.iter().enumerate() {
                    if i > 0 {
                        out.push(' ');
                    }
                    num(&mut out, v, opts);
                }
                out.push('\n');
            }
        }
        out
    }

    /// Writes [`Bvh::to_bvh_string`] to a file, atomically ([`crate::file::write_atomic`]: an
    /// existing file is replaced whole or not at all).
    pub fn write_file(
        &self,
        path: impl AsRef<std::path::Path>,
        opts: &WriteOptions,
    ) -> std::io::Result<()> {
        crate::file::write_atomic(path.as_ref(), self.to_bvh_string(opts).as_bytes())
    }
}

fn close(out: &mut String, sk: &super::Skeleton, j: usize, d: usize, opts: &WriteOptions) {
    let ind = "\t".repeat(d);
    if let Some(o) = sk.joints[j].end_site {
        let _ = write!(out, "{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET");
        for v in o {
            out.push(' ');
            num(out, v, opts);
        }
        let _ = writeln!(out, "\n{ind}\t}}");
    }
    let _ = writeln!(out, "{ind}}}");
}
