use super::*;

fn csv(text: &str) -> Result<WaypointFile, WaypointFileError> {
    parse_waypoints(text, WaypointFormat::Csv)
}

fn toml(text: &str) -> Result<WaypointFile, WaypointFileError> {
    parse_waypoints(text, WaypointFormat::Toml)
}

fn csv_err(text: &str) -> String {
    csv(text).expect_err("the CSV must be rejected").to_string()
}

fn toml_err(text: &str) -> String {
    toml(text)
        .expect_err("the TOML must be rejected")
        .to_string()
}

/// `n` CSV rows with times 1, 2, ... s (lines 2 ..= n + 1).
fn csv_rows(n: usize) -> String {
    let mut text = String::from("time_s,x,y,z\n");
    for i in 1..=n {
        text.push_str(&format!("{i},0.5,0,0.6\n"));
    }
    text
}

/// A unique path in the temporary directory, removed on drop.
struct TempFile(std::path::PathBuf);

impl TempFile {
    fn new(name: &str, contents: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("waypoint_file_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create the temp dir");
        let path = dir.join(name);
        std::fs::write(&path, contents).expect("write the temp file");
        Self(path)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
        // Empty only once every test's file is gone; the others keep it until then.
        if let Some(dir) = self.0.parent() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

const CSV_OK: &str = "\
# A square in the base frame.
time_s, x, y, z, qw, qx, qy, qz

1.5, 0.5, 0.0, 0.6, 1, 0, 0, 0
  # half-way
3,0.5,0.1,0.6,0.7071068,0,0,0.7071068
";

const TOML_OK: &str = r#"# Two poses in the tool frame.
frame = "tool"

[[waypoint]]
time_s = 2.0
translation_m = [0.5, 0.0, 0.6]
rotation = [1.0, 0.0, 0.0, 0.0]

[[waypoint]]
time_s = 4                      # integers are numbers too
translation_m = [
    0.5,
    0.1,
    0.6,
]
rotation = [0, 0, 0, 1]
"#;

#[test]
fn waypoint_count_limits() {
    assert_eq!(
        csv_err("time_s,x,y,z\n"),
        "no waypoints, at least 1 is required"
    );
    assert_eq!(
        csv(&csv_rows(MAX_FILE_WAYPOINTS)).unwrap().waypoints.len(),
        63
    );
    let e = csv(&csv_rows(80)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "line 65: too many waypoints: 80, at most 63 are allowed (waypoint 64 is on this line)"
    );
    let mut text = String::new();
    for i in 1..=64 {
        text.push_str(&format!(
            "[[waypoint]]\ntime_s = {i}\ntranslation_m = [0, 0, 0]\n"
        ));
    }
    assert_eq!(
        toml_err(&text),
        "line 190: too many waypoints: 64, at most 63 are allowed (waypoint 64 is on this line)"
    );
    assert_eq!(
        toml_err("frame = \"base\"\n"),
        "no waypoints, at least 1 is required"
    );
    assert_eq!(toml_err(""), "no waypoints, at least 1 is required");
}

#[test]
fn extensions() {
    let format = |p: &str| WaypointFormat::from_path(Path::new(p));
    assert_eq!(format("a/trajectory.csv").unwrap(), WaypointFormat::Csv);
    assert_eq!(format("T.TOML").unwrap(), WaypointFormat::Toml);
    assert_eq!(
        format("moves/trajectory.txt").unwrap_err().to_string(),
        "moves/trajectory.txt: unknown trajectory file extension `.txt`, expected `.csv` or \
         `.toml`"
    );
    assert_eq!(
        format("trajectory").unwrap_err().to_string(),
        "trajectory: the trajectory file name has no extension, expected `.csv` or `.toml`"
    );
}

#[test]
fn files_from_a_temp_dir() {
    let f = TempFile::new("square.csv", CSV_OK);
    assert_eq!(read_waypoint_file(&f.0).unwrap(), csv(CSV_OK).unwrap());
    let f = TempFile::new("tool.toml", TOML_OK);
    assert_eq!(read_waypoint_file(&f.0).unwrap().frame, Frame::Tool);

    // Errors start with the path as given.
    let f = TempFile::new("bad.csv", "time_s,x,y,z\n1,0,0,0\n2,0,0,x\n");
    let name = f.0.display().to_string();
    let e = read_waypoint_file(&f.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{name} line 3: column z: `x` is not a number")
    );
    assert_eq!(
        (e.line(), e.location().source_name.as_deref()),
        (Some(3), Some(&*name))
    );
    let f = TempFile::new("bad.toml", "frame = \"world\"\n");
    let e = read_waypoint_file(&f.0).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{} line 1: frame: ", f.0.display())),
        "{e}"
    );
    let f = TempFile::new("empty.toml", "");
    let e = read_waypoint_file(&f.0).unwrap_err().to_string();
    assert_eq!(
        e,
        format!("{}: no waypoints, at least 1 is required", f.0.display())
    );

    // Cannot read: absent, and not UTF-8.
    let absent = f.0.with_file_name("absent.csv");
    let e = read_waypoint_file(&absent).unwrap_err();
    assert!(matches!(e, WaypointFileError::Read { .. }));
    let e = e.to_string();
    let want = format!("{}: cannot read the trajectory file: ", absent.display());
    assert!(e.starts_with(&want) && e.len() > want.len(), "{e}");
    let f = TempFile::new("latin1.csv", "");
    std::fs::write(&f.0, b"time_s,x,y,z\n1,0,0,0 \xe9\n").unwrap();
    let e = read_waypoint_file(&f.0).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "{}: cannot read the trajectory file: ",
            f.0.display()
        )),
        "{e}"
    );
}

// The per-format tests, beside this file; they share the helpers above.
#[path = "tests_csv.rs"]
mod tests_csv;
#[path = "tests_toml.rs"]
mod tests_toml;
