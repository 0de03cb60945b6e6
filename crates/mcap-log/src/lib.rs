//! # mcap-log: one run as an MCAP log
//!
//! The one writer of the MCAP logs of `amca run --mcap`, `amca drive --mcap` and Python's
//! `Run.to_mcap`: a run's rows (run.csv's, every `record.decimation`-th control step, in
//! the columns of [`sim::RUN_COLUMNS`]), the frames of the image pipeline, the verdict, and
//! the resolved scenario and summary as metadata, for [Foxglove](https://foxglove.dev) and
//! any MCAP reader. The topics are [`TOPICS`], defined once (docs/mcap.md's table is
//! [`topics_markdown`], tested). Messages are JSON (message encoding `json`, schema encoding
//! `jsonschema`); where Foxglove has a well-known schema it is used by name
//! (`foxglove.JointStates`, `foxglove.FrameTransforms`, `foxglove.CompressedImage`), the
//! rest are `amca.*` objects whose fields are named as run.csv's columns and hold exactly
//! their values (shortest round-trip JSON numbers; an empty or non-finite cell is `null`).
//! Log and publish time: the simulated (or robot) time t in nanoseconds, rounded.
//!
//! ```
//! let sc = scenario::Scenario::from_toml("task.duration = 0.05").unwrap();
//! let source = mcap_log::Source {
//!     producer: "doc",
//!     scenario_toml: "",
//!     geometry: sc.geometry(),
//!     n_theta: sc.n_theta(),
//!     truth: true,
//!     images: false,
//! };
//! let mut log = mcap_log::McapLog::new(Vec::new(), &source).unwrap();
//! let mut rec = log.recorder(sc.decimation());
//! let outcome = scenario::run(&sc, &mut rec);
//! assert!(rec.take_error().is_none());
//! let bytes = log.finish(&sc.summary_json(&outcome.summary)).unwrap();
//! assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
//! ```

use base64::Engine as _;
use serde_json::{Map, Value, json};
use sim::{RunColumn, StepRecord};
use std::collections::BTreeMap;
use std::io::{self, Write};
use std::path::Path;

/// What a topic's messages hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An `amca.*` object: `t` and the listed run.csv fields, one message per row.
    Columns,
    /// `foxglove.JointStates` from `q`, `qd` and `tau` (effort left out where τ is not
    /// seen, as in `amca drive`), one message per row.
    JointStates,
    /// `foxglove.FrameTransforms` of the arm from `q` and the link lengths, one per row.
    Transforms,
    /// `foxglove.CompressedImage` (PNG) of every N-th camera frame (image pipeline only).
    Image,
    /// The task verdict (summary.json's `verdict`), one message at the last row's time.
    Verdict,
}

/// One topic of the log.
#[derive(Debug)]
pub struct Topic {
    /// The topic name.
    pub name: &'static str,
    /// The schema name (Foxglove's where one exists).
    pub schema: &'static str,
    /// What the messages hold.
    pub kind: Kind,
    /// The run.csv fields ([`sim::RUN_COLUMNS`] names) its messages carry.
    pub fields: &'static [&'static str],
    /// Whether it needs the truth (y_true), which a robot's record (`amca drive`) lacks.
    pub truth: bool,
    /// What it is.
    pub what: &'static str,
}

/// The topics, defined once: the writer, the schemas and docs/mcap.md's table come from
/// here. Every run.csv field is carried by one of them (tested).
pub const TOPICS: &[Topic] = &[
    Topic {
        name: "/joint_states",
        schema: "foxglove.JointStates",
        kind: Kind::JointStates,
        fields: &["q", "qd", "tau"],
        truth: false,
        what: "joints `joint1`, `joint2`: position q, velocity q̇, effort τ (left out where τ is not seen: `amca drive`)",
    },
    Topic {
        name: "/tf",
        schema: "foxglove.FrameTransforms",
        kind: Kind::Transforms,
        fields: &["q"],
        truth: false,
        what: "`base` → `link1` (rotation q1) → `link2` (at l1, rotation q2) → `target` (at l2), m",
    },
    Topic {
        name: "/feature",
        schema: "amca.Feature",
        kind: Kind::Columns,
        fields: &["t", "y", "frame"],
        truth: false,
        what: "the image feature as received (held frame, noise and latency included), px, and whether a new frame arrived",
    },
    Topic {
        name: "/feature/truth",
        schema: "amca.FeatureTruth",
        kind: Kind::Columns,
        fields: &["t", "yt"],
        truth: true,
        what: "the true projection of the end effector, px (not in `amca drive` logs: the controller does not see it)",
    },
    Topic {
        name: "/desired",
        schema: "amca.Desired",
        kind: Kind::Columns,
        fields: &["t", "yd", "e"],
        truth: false,
        what: "y_d(t_k) and the tracking error e = y − y_d, px",
    },
    Topic {
        name: "/command",
        schema: "amca.Command",
        kind: Kind::Columns,
        fields: &["t", "u", "sat"],
        truth: false,
        what: "the commanded voltage after saturation, V, and whether each axis saturated",
    },
    Topic {
        name: "/adaptation",
        schema: "amca.Adaptation",
        kind: Kind::Columns,
        fields: &["t", "theta", "lyapunov"],
        truth: false,
        what: "θ̂ used by the step's command (`theta1` … `thetaN`) and the Lyapunov function V, J (null where the law has none)",
    },
    Topic {
        name: "/camera/image",
        schema: "foxglove.CompressedImage",
        kind: Kind::Image,
        fields: &[],
        truth: false,
        what: "every N-th camera frame (n = 0, N, 2N, … and the last) as PNG, frame `camera`, at its capture time (`amca run --mcap` with `camera.pipeline = \"image\"` only)",
    },
    Topic {
        name: "/verdict",
        schema: "amca.Verdict",
        kind: Kind::Verdict,
        fields: &[],
        truth: false,
        what: "the task verdict (summary.json's `verdict`: `pass`, `failed`, `checks`, …) at the last row's time",
    },
];

/// The metadata records: (name, their keys, what they hold), in the order written.
pub const METADATA: &[(&str, &[&str], &str)] = &[
    (
        "scenario",
        &["scenario.toml"],
        "the resolved scenario, as the run folder's scenario.toml",
    ),
    (
        "summary",
        &["summary.json"],
        "the summary (the verdict with every check, θ̂'s parameters), as the run folder's summary.json",
    ),
    (
        "amca",
        &["producer", "version", "log_time"],
        "the command or function that wrote the log (`amca run`, `amca drive`, `amca.Run.to_mcap`), the amca version, what log time is",
    ),
];

/// docs/mcap.md's table of the metadata records (tested against it).
pub fn metadata_markdown() -> String {
    let mut t = String::from("| name | keys | what |\n|---|---|---|\n");
    for (name, keys, what) in METADATA {
        let keys: Vec<String> = keys.iter().map(|k| format!("`{k}`")).collect();
        t += &format!("| `{name}` | {} | {what} |\n", keys.join(", "));
    }
    t
}

/// How many messages a topic holds, as docs/mcap.md says.
pub fn count_rule(kind: Kind) -> &'static str {
    match kind {
        Kind::Columns | Kind::JointStates | Kind::Transforms => "one per run.csv row",
        Kind::Image => "one per kept frame",
        Kind::Verdict => "one",
    }
}

/// docs/mcap.md's table of the topics (tested against it).
pub fn topics_markdown() -> String {
    let mut t = String::from(
        "| topic | schema | messages | fields (run.csv columns) | what |\n|---|---|---|---|---|\n",
    );
    for topic in TOPICS {
        let fields: Vec<String> = topic.fields.iter().map(|f| format!("`{f}`")).collect();
        t += &format!(
            "| `{}` | `{}` | {} | {} | {} |\n",
            topic.name,
            topic.schema,
            count_rule(topic.kind),
            fields.join(", "),
            topic.what
        );
    }
    t
}

/// Why a log could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapLogError {
    /// The MCAP writer failed (its I/O included).
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// An I/O error outside the MCAP writer (creating or committing the file).
    #[error("{0}")]
    Io(#[from] io::Error),
    /// A row whose time cannot be a log time (negative, not finite, past year 2554).
    #[error("row {row}: time t = {t} s cannot be a log time (it must be finite, ≥ 0)")]
    Time {
        /// The row index.
        row: u64,
        /// Its t.
        t: f64,
    },
    /// A row with another number of values than run.csv's columns.
    #[error("row {row} has {got} values; run.csv has {expected} columns")]
    Row {
        /// The row index.
        row: u64,
        /// The columns.
        expected: usize,
        /// The values given.
        got: usize,
    },
    /// Column names that are not run.csv's for this θ̂ length.
    #[error(
        "the columns are not run.csv's for {n_theta} parameters: expected {expected}, got {got}"
    )]
    Columns {
        /// The parameter count.
        n_theta: usize,
        /// run.csv's header.
        expected: String,
        /// The names given.
        got: String,
    },
}

/// Where a log's rows come from.
#[derive(Debug, Clone, Copy)]
pub struct Source<'a> {
    /// The command or function writing it (`amca run`, `amca drive`, `amca.Run.to_mcap`).
    pub producer: &'a str,
    /// The resolved scenario (metadata `scenario`).
    pub scenario_toml: &'a str,
    /// The link lengths, for `/tf`.
    pub geometry: robot_model::Geometry,
    /// θ̂'s length (run.csv's `thetaN`).
    pub n_theta: usize,
    /// Whether the rows hold the truth (a simulation); without it (`amca drive`) the
    /// `/feature/truth` topic is left out.
    pub truth: bool,
    /// Whether camera frames will be added ([`McapLog::image`]); without them the
    /// `/camera/image` topic is left out.
    pub images: bool,
}

/// An MCAP log being written into `W`.
pub struct McapLog<W: Write> {
    w: mcap::Writer<mcap::write::NoSeek<W>>,
    channels: Vec<Option<u16>>,
    /// For each topic, the run.csv columns it carries: (name, field, position in the row).
    fields: Vec<Vec<(String, &'static RunColumn, usize)>>,
    columns: usize,
    geometry: robot_model::Geometry,
    row_buf: Vec<Option<f64>>,
    all: Vec<(String, &'static RunColumn, usize)>,
    rows: u64,
    sequence: u32,
    last_time: u64,
    scenario_toml: String,
    producer: String,
}

impl<W: Write> std::fmt::Debug for McapLog<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLog").field("rows", &self.rows).finish()
    }
}

/// The log time of `t` seconds: t·10⁹ ns, rounded.
pub fn log_time(t: f64) -> Option<u64> {
    let ns = (t * 1e9).round();
    (t.is_finite() && t >= 0.0 && ns < u64::MAX as f64).then_some(ns as u64)
}

fn stamp(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn number(v: Option<f64>) -> Value {
    v.and_then(serde_json::Number::from_f64)
        .map_or(Value::Null, Value::Number)
}

/// The JSON Schema of a topic's messages.
pub fn schema(topic: &Topic, n_theta: usize) -> Value {
    let time = json!({
        "type": "object", "title": "time",
        "properties": {"sec": {"type": "integer", "minimum": 0},
                       "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}
    });
    let vector = |names: &[&str]| {
        let props: Map<String, Value> = names
            .iter()
            .map(|n| (n.to_string(), json!({"type": "number"})))
            .collect();
        json!({"type": "object", "properties": props, "required": names})
    };
    match topic.kind {
        Kind::Columns => {
            let mut props = Map::new();
            let mut required = Vec::new();
            for (name, c, _) in topic_columns(topic, n_theta) {
                let mut ty = if c.flag {
                    json!({"type": "integer", "enum": [0, 1]})
                } else if c.name == "t" {
                    json!({"type": "number"})
                } else {
                    json!({"type": ["number", "null"]})
                };
                ty["description"] = Value::from(format!("{} ({})", c.what, c.unit));
                props.insert(name.clone(), ty);
                required.push(name);
            }
            json!({"title": topic.schema, "description": topic.what, "type": "object",
                   "properties": props, "required": required})
        }
        Kind::JointStates => json!({
            "title": topic.schema, "description": "The state of a set of joints at a given time.",
            "type": "object",
            "properties": {
                "timestamp": time,
                "joints": {"type": "array", "items": {
                    "title": "foxglove.JointState", "type": "object",
                    "properties": {"name": {"type": "string"}, "position": {"type": "number"},
                                   "velocity": {"type": "number"}, "acceleration": {"type": "number"},
                                   "effort": {"type": "number"}},
                    "required": ["name"]}}
            },
            "required": ["timestamp", "joints"]
        }),
        Kind::Transforms => json!({
            "title": topic.schema, "description": "An array of FrameTransform messages",
            "type": "object",
            "properties": {"transforms": {"type": "array", "items": {
                "title": "foxglove.FrameTransform", "type": "object",
                "properties": {
                    "timestamp": time, "parent_frame_id": {"type": "string"},
                    "child_frame_id": {"type": "string"},
                    "translation": vector(&["x", "y", "z"]),
                    "rotation": vector(&["x", "y", "z", "w"])
                },
                "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]}}},
            "required": ["transforms"]
        }),
        Kind::Image => json!({
            "title": topic.schema, "description": "A compressed image", "type": "object",
            "properties": {
                "timestamp": time, "frame_id": {"type": "string"},
                "data": {"type": "string", "contentEncoding": "base64"},
                "format": {"type": "string"}
            }
        }),
        Kind::Verdict => json!({
            "title": topic.schema, "description": topic.what, "type": "object",
            "properties": {
                "t": {"type": "number", "description": "the last row's time (s)"},
                "pass": {"type": "boolean"},
                "failed": {"type": "array", "items": {"type": "string"}},
                "warnings": {"type": "array", "items": {"type": "string"}},
                "checks": {"type": "array", "items": {"type": "object"}},
                "settling_time": {"type": ["number", "null"]},
                "criteria": {"type": "object"}
            }
        }),
    }
}

/// The run.csv columns (name, field, element) a topic carries, in file order.
pub fn topic_columns(topic: &Topic, n_theta: usize) -> Vec<(String, &'static RunColumn, usize)> {
    sim::run_columns(n_theta)
        .into_iter()
        .filter(|(_, c, _)| topic.fields.contains(&c.name))
        .collect()
}

impl<W: Write> McapLog<W> {
    /// A log into `out`: the header, a schema and a channel per topic of `source`.
    pub fn new(out: W, source: &Source<'_>) -> Result<Self, McapLogError> {
        let options = mcap::WriteOptions::new()
            .disable_seeking(true)
            .library(format!("amca mcap-log {}", env!("CARGO_PKG_VERSION")));
        let mut w = options.create(mcap::write::NoSeek::new(out))?;
        let all = sim::run_columns(source.n_theta);
        let mut channels = Vec::with_capacity(TOPICS.len());
        let mut fields = Vec::with_capacity(TOPICS.len());
        for topic in TOPICS {
            let cols: Vec<_> = all
                .iter()
                .enumerate()
                .filter(|(_, (_, c, _))| topic.fields.contains(&c.name))
                .map(|(k, (name, c, _))| (name.clone(), *c, k))
                .collect();
            fields.push(cols);
            if (topic.truth && !source.truth) || (topic.kind == Kind::Image && !source.images) {
                channels.push(None);
                continue;
            }
            let schema = serde_json::to_vec(&schema(topic, source.n_theta))
                .map_err(|e| McapLogError::Io(io::Error::other(e)))?;
            let id = w.add_schema(topic.schema, "jsonschema", &schema)?;
            let channel = w.add_channel(id, topic.name, "json", &BTreeMap::new())?;
            channels.push(Some(channel));
        }
        Ok(Self {
            w,
            channels,
            fields,
            columns: all.len(),
            geometry: source.geometry,
            row_buf: vec![None; all.len()],
            all,
            rows: 0,
            sequence: 0,
            last_time: 0,
            scenario_toml: source.scenario_toml.to_string(),
            producer: source.producer.to_string(),
        })
    }

    /// The rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    fn write(&mut self, topic: usize, time: u64, message: &Value) -> Result<(), McapLogError> {
        let Some(channel_id) = self.channels[topic] else {
            return Ok(());
        };
        let data = serde_json::to_vec(message).map_err(io::Error::other)?;
        self.sequence = self.sequence.wrapping_add(1);
        self.w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                sequence: self.sequence,
                log_time: time,
                publish_time: time,
            },
            &data,
        )?;
        Ok(())
    }

    /// One control step as a row (its values by [`sim::RUN_COLUMNS`], as run.csv has them).
    pub fn step(&mut self, s: &StepRecord) -> Result<(), McapLogError> {
        let mut row = std::mem::take(&mut self.row_buf);
        for (v, (_, c, i)) in row.iter_mut().zip(&self.all) {
            *v = (c.value)(s, *i);
        }
        let r = self.row(&row);
        self.row_buf = row;
        r
    }

    /// One row of run.csv's values in its column order (`None`: an empty cell; flags 0/1).
    pub fn row(&mut self, values: &[Option<f64>]) -> Result<(), McapLogError> {
        if values.len() != self.columns {
            return Err(McapLogError::Row {
                row: self.rows,
                expected: self.columns,
                got: values.len(),
            });
        }
        let t = values[0].unwrap_or(f64::NAN);
        let time = log_time(t).ok_or(McapLogError::Time { row: self.rows, t })?;
        for (k, topic) in TOPICS.iter().enumerate() {
            let value = |name: &str, i: usize| {
                self.all
                    .iter()
                    .position(|(_, c, e)| c.name == name && *e == i)
                    .and_then(|p| values[p])
            };
            let message = match topic.kind {
                Kind::Columns => {
                    let mut m = Map::new();
                    for (name, c, p) in &self.fields[k] {
                        let v = values[*p];
                        let v = if c.flag {
                            v.map_or(Value::Null, |x| Value::from(u8::from(x != 0.0)))
                        } else {
                            number(v)
                        };
                        m.insert(name.clone(), v);
                    }
                    Value::Object(m)
                }
                Kind::JointStates => {
                    let joints: Vec<Value> = (0..2)
                        .map(|i| {
                            let mut j = json!({
                                "name": format!("joint{}", i + 1),
                                "position": number(value("q", i)),
                                "velocity": number(value("qd", i)),
                            });
                            if let Some(tau) = value("tau", i).filter(|x| x.is_finite()) {
                                j["effort"] = number(Some(tau));
                            }
                            j
                        })
                        .collect();
                    json!({ "timestamp": stamp(time), "joints": joints })
                }
                Kind::Transforms => {
                    let q = [value("q", 0), value("q", 1)];
                    let (Some(q1), Some(q2)) = (q[0], q[1]) else {
                        continue;
                    };
                    let g = self.geometry;
                    let frame = |parent: &str, child: &str, x: f64, angle: f64| {
                        let half = 0.5 * angle;
                        json!({
                            "timestamp": stamp(time),
                            "parent_frame_id": parent,
                            "child_frame_id": child,
                            "translation": {"x": x, "y": 0.0, "z": 0.0},
                            "rotation": {"x": 0.0, "y": 0.0, "z": half.sin(), "w": half.cos()},
                        })
                    };
                    json!({ "transforms": [
                        frame("base", "link1", 0.0, q1),
                        frame("link1", "link2", g.l1, q2),
                        frame("link2", "target", g.l2, 0.0),
                    ]})
                }
                Kind::Image | Kind::Verdict => continue,
            };
            self.write(k, time, &message)?;
        }
        self.rows += 1;
        self.last_time = time;
        Ok(())
    }

    /// Camera frame `frame`, captured at `t` s, as PNG bytes.
    pub fn image(&mut self, frame: u64, t: f64, png: &[u8]) -> Result<(), McapLogError> {
        let time = log_time(t).ok_or(McapLogError::Time { row: frame, t })?;
        let k = topic_index(Kind::Image);
        let message = json!({
            "timestamp": stamp(time),
            "frame_id": "camera",
            "data": base64::engine::general_purpose::STANDARD.encode(png),
            "format": "png",
        });
        self.write(k, time, &message)
    }

    /// A recorder writing every `decimation`-th step (run.csv's rows) into this log.
    pub fn recorder(&mut self, decimation: u32) -> LogRecorder<'_, W> {
        LogRecorder {
            log: self,
            decimation: u64::from(decimation.max(1)),
            seen: 0,
            error: None,
        }
    }

    /// Writes the verdict and the metadata (the resolved scenario, `summary`, the writer),
    /// ends the file and returns the writer.
    pub fn finish(mut self, summary: &Value) -> Result<W, McapLogError> {
        let mut verdict = summary.get("verdict").cloned().unwrap_or(Value::Null);
        if let Value::Object(m) = &mut verdict {
            m.insert("t".into(), Value::from(self.last_time as f64 / 1e9));
        }
        let time = self.last_time;
        self.write(topic_index(Kind::Verdict), time, &verdict)?;
        let pretty = serde_json::to_string_pretty(summary).map_err(io::Error::other)?;
        let value = |key: &str| -> String {
            match key {
                "scenario.toml" => self.scenario_toml.clone(),
                "summary.json" => pretty.clone(),
                "producer" => self.producer.clone(),
                "version" => env!("CARGO_PKG_VERSION").to_string(),
                "log_time" => "simulated (or robot) time t of each row, in ns, rounded".to_string(),
                _ => String::new(),
            }
        };
        let records: Vec<mcap::records::Metadata> = METADATA
            .iter()
            .map(|(name, keys, _)| mcap::records::Metadata {
                name: name.to_string(),
                metadata: keys.iter().map(|k| (k.to_string(), value(k))).collect(),
            })
            .collect();
        for record in &records {
            self.w.write_metadata(record)?;
        }
        self.w.finish()?;
        Ok(self.w.into_inner().into_inner())
    }
}

fn topic_index(kind: Kind) -> usize {
    TOPICS.iter().position(|t| t.kind == kind).unwrap_or(0)
}

impl McapLog<records::AtomicFile> {
    /// A log written to `path` atomically (`records::AtomicFile`): the file appears only
    /// when [`commit`](Self::commit) succeeds; dropped before, nothing is left.
    pub fn create(path: &Path, source: &Source<'_>) -> Result<Self, McapLogError> {
        Self::new(records::AtomicFile::create(path)?, source)
    }

    /// [`finish`](Self::finish), then the rename into place.
    pub fn commit(self, summary: &Value) -> Result<(), McapLogError> {
        Ok(self.finish(summary)?.commit()?)
    }
}

/// Writes every `decimation`-th step into a log ([`McapLog::recorder`]); the first error
/// is kept ([`take_error`](Self::take_error)) rather than stopping the run, so the run's
/// folder is still written.
pub struct LogRecorder<'a, W: Write> {
    log: &'a mut McapLog<W>,
    decimation: u64,
    seen: u64,
    error: Option<McapLogError>,
}

impl<W: Write> LogRecorder<'_, W> {
    /// The first error, if any.
    pub fn take_error(&mut self) -> Option<McapLogError> {
        self.error.take()
    }
}

impl<W: Write> sim::Recorder for LogRecorder<'_, W> {
    fn record(&mut self, step: &StepRecord) -> io::Result<()> {
        if self.error.is_none() && self.seen.is_multiple_of(self.decimation) {
            self.error = self.log.step(step).err();
        }
        self.seen += 1;
        Ok(())
    }
}

/// Checks that `names` are run.csv's columns for `n_theta` parameters (Python's `Run`).
pub fn check_columns(names: &[String], n_theta: usize) -> Result<(), McapLogError> {
    let expected: Vec<String> = sim::run_columns(n_theta).into_iter().map(|c| c.0).collect();
    if names == expected {
        Ok(())
    } else {
        Err(McapLogError::Columns {
            n_theta,
            expected: expected.join(","),
            got: names.join(","),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_run_column_is_on_a_topic() {
        for c in sim::RUN_COLUMNS {
            assert!(
                TOPICS.iter().any(|t| t.fields.contains(&c.name)),
                "run.csv's {} is on no topic of mcap_log::TOPICS",
                c.name
            );
        }
        for t in TOPICS {
            for f in t.fields {
                assert!(
                    sim::RUN_COLUMNS.iter().any(|c| c.name == *f),
                    "{}: {f} is no run.csv field",
                    t.name
                );
            }
        }
    }

    #[test]
    fn docs_mcap_md_has_the_topics_table() {
        let doc = include_str!("../../../docs/mcap.md");
        assert!(
            doc.contains(&topics_markdown()),
            "docs/mcap.md's topic table differs from mcap_log::TOPICS; it should read:\n{}",
            topics_markdown()
        );
        assert!(
            doc.contains(&metadata_markdown()),
            "docs/mcap.md's metadata table differs from mcap_log::METADATA; it should read:\n{}",
            metadata_markdown()
        );
    }

    #[test]
    fn the_foxglove_layout_names_topics_and_fields_that_exist() {
        let layout: Value =
            serde_json::from_str(include_str!("../../../docs/foxglove-layout.json")).unwrap();
        let panels = layout["configById"].as_object().unwrap();
        let mut paths = Vec::new();
        for (id, config) in panels {
            for p in config["paths"].as_array().into_iter().flatten() {
                paths.push(p["value"].as_str().unwrap().to_string());
            }
            for key in ["topicPath"] {
                if let Some(t) = config[key].as_str() {
                    paths.push(t.to_string());
                }
            }
            if let Some(t) = config["imageMode"]["imageTopic"].as_str() {
                paths.push(t.to_string());
            }
            assert!(
                layout["layout"].to_string().contains(&format!("\"{id}\"")),
                "{id} is configured but not placed"
            );
        }
        assert!(paths.len() > 10, "{paths:?}");
        for path in paths {
            let topic = TOPICS
                .iter()
                .filter(|t| path == t.name || path.starts_with(&format!("{}.", t.name)))
                .max_by_key(|t| t.name.len())
                .unwrap_or_else(|| panic!("{path}: no such topic"));
            let Some(field) = path.strip_prefix(&format!("{}.", topic.name)) else {
                continue;
            };
            match topic.kind {
                Kind::Columns => assert!(
                    topic_columns(topic, 8).iter().any(|(n, _, _)| n == field),
                    "{path}: {} has no field {field}",
                    topic.name
                ),
                Kind::JointStates => {
                    let (joint, what) = field.split_once('.').unwrap();
                    assert!(["joints[0]", "joints[1]"].contains(&joint), "{path}");
                    assert!(["position", "velocity", "effort"].contains(&what), "{path}");
                }
                _ => panic!("{path}: plots a field of {}", topic.name),
            }
        }
    }

    #[test]
    fn log_times_are_nanoseconds_and_bad_times_are_refused() {
        assert_eq!(log_time(0.0), Some(0));
        assert_eq!(log_time(1.5e-3), Some(1_500_000));
        assert_eq!(log_time(10.0), Some(10_000_000_000));
        for t in [-1.0, f64::NAN, f64::INFINITY, 1e12] {
            assert_eq!(log_time(t), None, "{t}");
        }
    }
}
