//! BVH motion capture files: the HIERARCHY (ROOT / JOINT / End Site, OFFSET, CHANNELS in any
//! order) and the MOTION table (Frames, Frame Time, one row of numbers per frame).
//!
//! Rotation channels compose in the order they are listed: `CHANNELS 6 Xposition Yposition
//! Zposition Zrotation Xrotation Yrotation` means `R = Rz · Rx · Ry` acting on column vectors, and a
//! joint's global rotation is `G = G_parent · R`. Angles are degrees. Errors give the line number.

use std::path::{Path, PathBuf};

use crate::error::PoseError;
use crate::rotation::{IDENTITY, Mat3, mul, rot_x, rot_y, rot_z};

/// One value per frame that a joint reads from the MOTION table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BvhChannel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl BvhChannel {
    fn parse(token: &str) -> Option<Self> {
        Some(match token.to_ascii_lowercase().as_str() {
            "xposition" => Self::Xposition,
            "yposition" => Self::Yposition,
            "zposition" => Self::Zposition,
            "xrotation" => Self::Xrotation,
            "yrotation" => Self::Yrotation,
            "zrotation" => Self::Zrotation,
            _ => return None,
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    /// The name as written (e.g. `mixamorig:LeftArm`).
    pub name: String,
    /// Index of the parent joint; `None` for the root.
    pub parent: Option<usize>,
    /// Position relative to the parent in the rest pose (file units).
    pub offset: [f64; 3],
    pub channels: Vec<BvhChannel>,
    /// Offset of the End Site under this joint, if any.
    pub end_site: Option<[f64; 3]>,
    /// Index of this joint's first channel in a frame row.
    pub first_channel: usize,
}

/// A parsed BVH file. Joints are in file order, so every parent precedes its children.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    pub file: PathBuf,
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// Number of channels per frame row.
    pub channel_count: usize,
    /// Frame rows back to back, `channel_count` values each.
    values: Vec<f64>,
}

impl Bvh {
    pub fn frame_count(&self) -> usize {
        self.values.len() / self.channel_count.max(1)
    }

    /// The values of frame `frame` (must be `< frame_count()`).
    pub fn frame(&self, frame: usize) -> &[f64] {
        &self.values[frame * self.channel_count..(frame + 1) * self.channel_count]
    }

    /// Rest-pose joint positions (all rotations zero), root at its offset.
    pub fn rest_positions(&self) -> Vec<[f64; 3]> {
        let mut out: Vec<[f64; 3]> = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let base = joint.parent.map_or([0.0; 3], |p| out[p]);
            out.push([0, 1, 2].map(|i| base[i] + joint.offset[i]));
        }
        out
    }

    /// Global rotations of all joints at `frame`, relative to the rest pose.
    pub fn global_rotations(&self, frame: usize) -> Vec<Mat3> {
        let row = self.frame(frame);
        let mut out: Vec<Mat3> = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let mut local = IDENTITY;
            for (k, channel) in joint.channels.iter().enumerate() {
                let angle = row[joint.first_channel + k].to_radians();
                let step = match channel {
                    BvhChannel::Xrotation => rot_x(angle),
                    BvhChannel::Yrotation => rot_y(angle),
                    BvhChannel::Zrotation => rot_z(angle),
                    _ => continue,
                };
                local = mul(&local, &step);
            }
            out.push(match joint.parent {
                Some(p) => mul(&out[p], &local),
                None => local,
            });
        }
        out
    }
}

/// Deepest joint chain a BVH may have. Motion-capture skeletons are a few tens of joints deep
/// (root to fingertip); this leaves ample room while bounding the parser's recursion.
const MAX_JOINT_DEPTH: usize = 256;

/// Reads and parses a BVH file.
pub fn read_bvh(path: impl AsRef<Path>) -> Result<Bvh, PoseError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| PoseError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    parse_bvh(&text, path)
}

/// Parses BVH text; `file` names it in errors.
pub fn parse_bvh(text: &str, file: &Path) -> Result<Bvh, PoseError> {
    Parser::new(text, file).parse()
}

/// A whitespace token and the 1-based line it is on.
#[derive(Clone, Copy)]
struct Token<'a> {
    line: usize,
    text: &'a str,
}

struct Parser<'a> {
    file: &'a Path,
    lines: Vec<&'a str>,
    tokens: Vec<Token<'a>>,
    next: usize,
    joints: Vec<BvhJoint>,
    channel_count: usize,
}

impl<'a> Parser<'a> {
    fn new(text: &'a str, file: &'a Path) -> Self {
        let lines: Vec<&str> = text.lines().collect();
        let tokens = lines
            .iter()
            .enumerate()
            .flat_map(|(i, line)| {
                line.split_whitespace()
                    .map(move |text| Token { line: i + 1, text })
            })
            .collect();
        Self {
            file,
            lines,
            tokens,
            next: 0,
            joints: Vec::new(),
            channel_count: 0,
        }
    }

    fn error(
        &self,
        line: usize,
        what: &str,
        expected: &str,
        found: impl Into<String>,
    ) -> PoseError {
        PoseError::BvhSyntax {
            file: self.file.to_path_buf(),
            line,
            what: what.to_string(),
            expected: expected.to_string(),
            found: found.into(),
        }
    }

    /// The line a "found end of file" error points at: the file's last line.
    fn end_line(&self) -> usize {
        self.lines.len().max(1)
    }

    fn take(&mut self, what: &str, expected: &str) -> Result<Token<'a>, PoseError> {
        let token = self
            .tokens
            .get(self.next)
            .copied()
            .ok_or_else(|| self.error(self.end_line(), what, expected, "end of file"))?;
        self.next += 1;
        Ok(token)
    }

    fn expect(&mut self, keyword: &str, what: &str) -> Result<Token<'a>, PoseError> {
        let token = self.take(what, &format!("{keyword:?}"))?;
        if token.text.eq_ignore_ascii_case(keyword) {
            Ok(token)
        } else {
            Err(self.error(
                token.line,
                what,
                &format!("{keyword:?}"),
                format!("{:?}", token.text),
            ))
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, PoseError> {
        let token = self.take(what, "a number")?;
        parse_finite(token.text)
            .ok_or_else(|| self.error(token.line, what, "a number", format!("{:?}", token.text)))
    }

    fn offset(&mut self, joint: &str) -> Result<[f64; 3], PoseError> {
        self.expect("OFFSET", &format!("joint {joint:?}"))?;
        let what = format!("OFFSET of joint {joint:?}");
        Ok([
            self.number(&what)?,
            self.number(&what)?,
            self.number(&what)?,
        ])
    }

    /// The rest of the keyword's line, which is the joint name (names may contain spaces).
    fn name(&mut self, keyword: Token<'a>) -> Result<String, PoseError> {
        let mut parts = Vec::new();
        while let Some(token) = self.tokens.get(self.next) {
            if token.line != keyword.line || token.text == "{" {
                break;
            }
            parts.push(token.text);
            self.next += 1;
        }
        if parts.is_empty() {
            return Err(self.error(keyword.line, keyword.text, "a joint name", "nothing"));
        }
        Ok(parts.join(" "))
    }

    fn parse(mut self) -> Result<Bvh, PoseError> {
        self.expect("HIERARCHY", "file start")?;
        let root = self.expect("ROOT", "hierarchy")?;
        self.joint(root, None, 0)?;
        let motion = self.expect("MOTION", "after the hierarchy")?;
        if self.channel_count == 0 {
            return Err(self.error(motion.line, "hierarchy", "at least one channel", "none"));
        }
        let frames_token = self.expect("Frames:", "motion header")?;
        let count_token = self.take("frame count", "a whole number")?;
        let frames: usize = count_token.text.parse().map_err(|_| {
            self.error(
                count_token.line,
                "frame count",
                "a whole number",
                format!("{:?}", count_token.text),
            )
        })?;
        if frames == 0 {
            return Err(self.error(frames_token.line, "frame count", "at least 1 frame", "0"));
        }
        self.expect("Frame", "motion header")?;
        let time_token = self.expect("Time:", "motion header")?;
        let frame_time = self.number("Frame Time")?;
        if frame_time <= 0.0 {
            return Err(self.error(
                time_token.line,
                "Frame Time",
                "seconds > 0",
                frame_time.to_string(),
            ));
        }
        let values = self.frame_rows(time_token.line, frames)?;
        Ok(Bvh {
            file: self.file.to_path_buf(),
            joints: self.joints,
            frame_time,
            channel_count: self.channel_count,
            values,
        })
    }

    /// Parses one ROOT or JOINT block after its keyword token; `depth` counts its ancestors.
    fn joint(
        &mut self,
        keyword: Token<'a>,
        parent: Option<usize>,
        depth: usize,
    ) -> Result<(), PoseError> {
        let name = self.name(keyword)?;
        let block = format!("joint {name:?}");
        // Each level is one recursion: a bound keeps a malicious file from overflowing the stack.
        if depth > MAX_JOINT_DEPTH {
            return Err(self.error(
                keyword.line,
                &block,
                &format!("joints nested at most {MAX_JOINT_DEPTH} deep"),
                "a deeper chain",
            ));
        }
        self.expect("{", &block)?;
        let offset = self.offset(&name)?;
        let index = self.joints.len();
        self.joints.push(BvhJoint {
            name: name.clone(),
            parent,
            offset,
            channels: Vec::new(),
            end_site: None,
            first_channel: self.channel_count,
        });
        loop {
            let token = self.take(&block, "CHANNELS, JOINT, End Site or \"}\"")?;
            match token.text {
                "}" => return Ok(()),
                t if t.eq_ignore_ascii_case("CHANNELS") => self.channels(index, token)?,
                t if t.eq_ignore_ascii_case("JOINT") => {
                    self.joint(token, Some(index), depth + 1)?
                }
                t if t.eq_ignore_ascii_case("End") => {
                    self.expect("Site", &block)?;
                    self.expect("{", &format!("End Site of {block}"))?;
                    let site = self.offset(&format!("{name} End Site"))?;
                    self.expect("}", &format!("End Site of {block}"))?;
                    self.joints[index].end_site = Some(site);
                }
                other => {
                    return Err(self.error(
                        token.line,
                        &block,
                        "CHANNELS, JOINT, End Site or \"}\"",
                        format!("{other:?}"),
                    ));
                }
            }
        }
    }

    fn channels(&mut self, joint: usize, keyword: Token<'a>) -> Result<(), PoseError> {
        let what = format!("CHANNELS of joint {:?}", self.joints[joint].name);
        if !self.joints[joint].channels.is_empty() {
            return Err(self.error(
                keyword.line,
                &what,
                "one CHANNELS line per joint",
                "a second one",
            ));
        }
        let count_token = self.take(&what, "a channel count")?;
        let count: usize = count_token.text.parse().map_err(|_| {
            self.error(
                count_token.line,
                &what,
                "a channel count",
                format!("{:?}", count_token.text),
            )
        })?;
        let mut channels = Vec::with_capacity(count.min(6));
        for k in 0..count {
            let expected = format!("{count} channel names (Xposition ... Zrotation) on the line");
            let token = match self.tokens.get(self.next) {
                Some(token) if token.line == keyword.line => *token,
                _ => return Err(self.error(keyword.line, &what, &expected, format!("{k}"))),
            };
            self.next += 1;
            let channel = BvhChannel::parse(token.text).ok_or_else(|| {
                self.error(token.line, &what, &expected, format!("{:?}", token.text))
            })?;
            channels.push(channel);
        }
        self.joints[joint].first_channel = self.channel_count;
        self.joints[joint].channels = channels;
        self.channel_count += count;
        Ok(())
    }

    /// Reads the frame rows: every non-blank line after the Frame Time line is one frame.
    fn frame_rows(&self, header_line: usize, frames: usize) -> Result<Vec<f64>, PoseError> {
        let width = self.channel_count;
        let mut values = Vec::with_capacity(frames.saturating_mul(width).min(1 << 24));
        let mut seen = 0;
        for (i, line) in self.lines.iter().enumerate().skip(header_line) {
            let line_no = i + 1;
            if line.trim().is_empty() {
                continue;
            }
            if seen == frames {
                return Err(self.error(
                    line_no,
                    "motion data",
                    &format!("{frames} frame rows, as Frames: declares"),
                    "another row",
                ));
            }
            let what = format!("frame {seen}");
            let mut count = 0;
            for token in line.split_whitespace() {
                let value = parse_finite(token).ok_or_else(|| {
                    self.error(
                        line_no,
                        &format!("{what}, value {count}"),
                        "a number",
                        format!("{token:?}"),
                    )
                })?;
                values.push(value);
                count += 1;
            }
            if count != width {
                return Err(self.error(
                    line_no,
                    &what,
                    &format!("{width} values (one per channel)"),
                    format!("{count} values"),
                ));
            }
            seen += 1;
        }
        if seen < frames {
            return Err(self.error(
                self.end_line(),
                "motion data",
                &format!("{frames} frame rows, as Frames: declares"),
                format!("{seen} rows before the end of the file (truncated?)"),
            ));
        }
        Ok(values)
    }
}

fn parse_finite(text: &str) -> Option<f64> {
    text.parse::<f64>().ok().filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::apply;

    const SMALL: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 1 0 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 2 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 0 90 0
";

    fn parse(text: &str) -> Result<Bvh, PoseError> {
        parse_bvh(text, Path::new("clip.bvh"))
    }

    /// Found with tests/corpus/bvh/deep_nesting.bvh (tests/robustness.rs): 50,000 nested joints overflowed
    /// the stack (an abort). Now a chain past the limit is an error at the joint's line, and one
    /// at the limit still parses.
    #[test]
    fn joint_chains_deeper_than_the_limit_are_an_error_not_a_stack_overflow() {
        let nested = |depth: usize| {
            let mut text =
                String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n");
            text.push_str(&"JOINT j\n{\nOFFSET 0 1 0\n".repeat(depth));
            text.push_str(&"}\n".repeat(depth + 1));
            text.push_str("MOTION\nFrames: 1\nFrame Time: 0.1\n0\n");
            text
        };
        let at_limit = parse(&nested(MAX_JOINT_DEPTH)).unwrap();
        assert_eq!(at_limit.joints.len(), MAX_JOINT_DEPTH + 1);
        for depth in [MAX_JOINT_DEPTH + 1, 50_000] {
            let err = parse(&nested(depth)).unwrap_err().to_string();
            // The first joint past the limit: ROOT's block is 5 lines, each JOINT 3 more.
            let line = 5 + 3 * MAX_JOINT_DEPTH + 1;
            assert!(
                err.starts_with(&format!("clip.bvh:{line}: joint \"j\"")),
                "{err}"
            );
            assert!(err.contains("nested at most 256 deep"), "{err}");
        }
    }

    #[test]
    fn parses_hierarchy_channels_and_frames() {
        let bvh = parse(SMALL).unwrap();
        assert_eq!(bvh.joints.len(), 2);
        assert_eq!(bvh.joints[1].name, "Arm");
        assert_eq!(bvh.joints[1].parent, Some(0));
        assert_eq!(bvh.joints[1].first_channel, 6);
        assert_eq!(bvh.joints[1].end_site, Some([2.0, 0.0, 0.0]));
        assert_eq!(bvh.channel_count, 9);
        assert_eq!(bvh.frame_count(), 2);
        assert_eq!(bvh.frame(1)[..3], [1.0, 2.0, 3.0]);
        assert!((bvh.frame_time - 0.0333333).abs() < 1e-12);
        assert_eq!(bvh.rest_positions()[1], [1.0, 0.0, 0.0]);
        // Frame 1: root Zrotation 90 turns +X to +Y; the arm's own Xrotation 90 turns about the
        // root-rotated X axis (now +Y), so the end site stays along +Y.
        let g = bvh.global_rotations(1);
        let arm_dir = apply(&g[1], [1.0, 0.0, 0.0]);
        assert!((arm_dir[1] - 1.0).abs() < 1e-12, "{arm_dir:?}");
        let up = apply(&g[1], [0.0, 0.0, 1.0]);
        // Z rotated by X(90) -> -Y in the arm frame, then by the root's Z(90) -> +X.
        assert!((up[0] - 1.0).abs() < 1e-12, "{up:?}");
    }

    #[test]
    fn channel_order_sets_the_composition_order() {
        // Same angles, different order: "Yrotation Xrotation" = Ry·Rx, "Xrotation Yrotation" = Rx·Ry.
        let text = |order: &str| {
            SMALL
                .replace("Yrotation Xrotation Zrotation", order)
                .replace("1 2 3 90 0 0 0 90 0", "0 0 0 0 0 0 90 90 0")
        };
        let a = parse(&text("Yrotation Xrotation Zrotation"))
            .unwrap()
            .global_rotations(1)[1];
        let b = parse(&text("Xrotation Yrotation Zrotation"))
            .unwrap()
            .global_rotations(1)[1];
        let expect_a = mul(&rot_y(90f64.to_radians()), &rot_x(90f64.to_radians()));
        let expect_b = mul(&rot_x(90f64.to_radians()), &rot_y(90f64.to_radians()));
        crate::rotation::tests::assert_mat_close(&a, &expect_a, 1e-12);
        crate::rotation::tests::assert_mat_close(&b, &expect_b, 1e-12);
    }

    #[test]
    fn malformed_files_give_the_line_and_what_was_found() {
        let cases: Vec<(String, Vec<&str>)> = vec![
            // Truncated: Frames says 2, one row present.
            (
                SMALL.replace("1 2 3 90 0 0 0 90 0\n", ""),
                vec!["clip.bvh:19", "2 frame rows", "1 rows before the end"],
            ),
            // A row with 8 of 9 values.
            (
                SMALL.replace("1 2 3 90 0 0 0 90 0", "1 2 3 90 0 0 0 90"),
                vec!["clip.bvh:20", "frame 1", "9 values", "found 8 values"],
            ),
            (
                SMALL.replace("1 2 3 90 0 0 0 90 0", "1 2 3 90 zero 0 0 90 0"),
                vec!["clip.bvh:20", "frame 1, value 4", "a number", "\"zero\""],
            ),
            (
                SMALL.replace("1 2 3 90 0 0 0 90 0", "1 2 3 90 nan 0 0 90 0"),
                vec!["clip.bvh:20", "\"nan\""],
            ),
            // Hierarchy cut off in the middle.
            (
                SMALL[..SMALL.find("End Site").unwrap()].to_string(),
                vec!["clip.bvh:10", "end of file"],
            ),
            (
                SMALL.replace("CHANNELS 3 Yrotation", "CHANNELS 3 Wrotation"),
                vec!["clip.bvh:9", "\"Wrotation\""],
            ),
            (
                SMALL.replace(
                    "CHANNELS 3 Yrotation Xrotation Zrotation",
                    "CHANNELS 3 Yrotation Xrotation",
                ),
                vec!["clip.bvh:9", "3 channel names", "found 2"],
            ),
            (
                SMALL.replace("OFFSET 1 0 0", "OFFSET 1 0 x"),
                vec!["clip.bvh:8", "OFFSET of joint \"Arm\"", "\"x\""],
            ),
            (
                SMALL.replace("Frames: 2", "Frames: 0"),
                vec!["clip.bvh:17", "at least 1 frame"],
            ),
            (
                format!("{SMALL}0 0 0 0 0 0 0 0 0\n"),
                vec!["clip.bvh:21", "2 frame rows", "another row"],
            ),
        ];
        for (text, needles) in cases {
            let message = parse(&text).unwrap_err().to_string();
            for needle in needles {
                assert!(message.contains(needle), "{message:?} lacks {needle:?}");
            }
        }
    }

    #[test]
    fn read_bvh_names_a_missing_file() {
        let message = read_bvh("/nonexistent/walk.bvh").unwrap_err().to_string();
        assert!(
            message.contains("/nonexistent/walk.bvh") && message.contains("cannot read"),
            "{message}"
        );
    }
}
