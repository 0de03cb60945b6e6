//! The two CSV files about camera frames, each defined once: `frames.csv` of `amca render`
//! (one row per camera frame n of a run) and the output of `amca track` (one row per image
//! file, in the order given). Their writers, `--help` and the docs' column lists derive
//! from these tables (a test checks the README and docs/vision.md).

/// One column of a frame table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameColumn {
    /// The header name.
    pub name: &'static str,
    /// Unit ("" for none).
    pub unit: &'static str,
    /// What it holds.
    pub what: &'static str,
}

const fn col(name: &'static str, unit: &'static str, what: &'static str) -> FrameColumn {
    FrameColumn { name, unit, what }
}

/// `frames.csv` of `amca render`.
pub const FRAMES_CSV: &[FrameColumn] = &[
    col(
        "frame",
        "",
        "the camera frame number n (frame n is exposed at n / f_cam)",
    ),
    col("t", "s", "its capture time t_n"),
    col("file", "", "its PNG, frame-NNNNNN.png (NNNNNN = n)"),
    col(
        "u_true",
        "px",
        "the true centroid's u (the projection of the true arm)",
    ),
    col("v_true", "px", "the true centroid's v"),
    col(
        "u",
        "px",
        "the centroid the loop's pipeline measured (empty when it failed)",
    ),
    col("v", "px", "its v (empty when it failed)"),
    col("status", "", "ok, or failed (the pipeline lost the target)"),
];

/// The output of `amca track`.
pub const TRACK_CSV: &[FrameColumn] = &[
    col(
        "index",
        "",
        "the file's position among the files given, from 0 (not a camera frame number)",
    ),
    col("file", "", "the image file (CSV-quoted when needed)"),
    col(
        "u",
        "px",
        "the tracked centroid's u, 4 decimals (empty unless the status is ok)",
    ),
    col("v", "px", "its v"),
    col(
        "area",
        "px",
        "the blob's area in pixels (empty unless the status is ok)",
    ),
    col(
        "status",
        "",
        "ok; or why the tracker lost the target (left-image, left-region, area-changed, shape-changed, nothing-above-threshold); or why the frame was not tracked: unreadable (not a PNG/PGM/PPM it can decode, or the file cannot be read), too-large (above --max-frame-bytes or the pixel limit), size-differs (not the size of the first frame read)",
    ),
];

/// The header line of `table` (without a line break).
pub fn header(table: &[FrameColumn]) -> String {
    table.iter().map(|c| c.name).collect::<Vec<_>>().join(",")
}

/// `--help` text: the columns, one per line.
pub fn help(file: &str, table: &[FrameColumn]) -> String {
    let mut s = format!("Columns of {file}:\n");
    for c in table {
        let unit = if c.unit.is_empty() {
            String::new()
        } else {
            format!(" [{}]", c.unit)
        };
        s += &format!("  {:<8}{unit} {}\n", c.name, c.what);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_docs_name_the_columns_as_the_tables_do() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for doc in ["README.md", "docs/vision.md", "xtask/src/vision.rs"] {
            let text = std::fs::read_to_string(root.join(doc)).unwrap();
            let track = format!("`{}`", header(TRACK_CSV));
            assert!(text.contains(&track), "{doc} does not give {track}");
            assert!(
                !text.contains("`frame,file,u,v,area,status`"),
                "{doc} still names amca track's index `frame`"
            );
        }
    }

    #[test]
    fn names_are_unique_and_the_frame_number_means_one_thing() {
        for t in [FRAMES_CSV, TRACK_CSV] {
            let mut names: Vec<&str> = t.iter().map(|c| c.name).collect();
            names.sort_unstable();
            names.dedup();
            assert_eq!(names.len(), t.len());
        }
        // `frame` is the camera frame number wherever it appears; track's order is `index`.
        assert!(!TRACK_CSV.iter().any(|c| c.name == "frame"));
        assert_eq!(FRAMES_CSV[0].name, "frame");
    }
}
