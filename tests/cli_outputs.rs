//! What the commands that write files check before they start, and how
//! they write: `table build` estimates a grid's size and time up front and
//! refuses one beyond its limits; `curve` checks its two outputs before it
//! computes anything and writes both or neither.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"));
    c.current_dir(ROOT);
    c
}

/// The exit code, stdout and stderr of `cmd` and how long it ran; kills
/// it and panics when it runs longer than `limit`. The outputs go to files
/// (a pipe nobody reads could block the command).
fn run_within(cmd: &mut Command, limit: Duration) -> (Option<i32>, String, String, Duration) {
    let dir = tempfile::tempdir().unwrap();
    let (out, err) = (dir.path().join("out"), dir.path().join("err"));
    let t0 = Instant::now();
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!(
                "{cmd:?} still ran after {limit:?}; its stderr: {}",
                std::fs::read_to_string(&err).unwrap()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let elapsed = t0.elapsed();
    (
        status.code(),
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(&err).unwrap(),
        elapsed,
    )
}

/// The shipped grid config with `breakpoints(axis index)` in place of each
/// axis's breakpoints and the bus file named by its absolute path.
fn grid_with(breakpoints: impl Fn(usize) -> Vec<f64>, windows: Option<&str>) -> String {
    let shipped = std::fs::read_to_string(format!("{ROOT}/config/grid.toml")).unwrap();
    let mut axis = 0;
    let mut text = String::new();
    let mut in_windows = false;
    for line in shipped.lines() {
        if line.starts_with("bus = ") {
            text.push_str(&format!("bus = \"{ROOT}/config/bus.toml\"\n"));
        } else if line.starts_with("breakpoints = ") {
            let values: Vec<String> = breakpoints(axis).iter().map(|v| format!("{v:?}")).collect();
            text.push_str(&format!("breakpoints = [{}]\n", values.join(", ")));
            axis += 1;
        } else if line.starts_with("[[window]]") && windows.is_some() {
            in_windows = true;
        } else if !in_windows {
            text.push_str(line);
            text.push('\n');
        }
    }
    assert_eq!(axis, 4, "the shipped grid has four axes");
    if let Some(w) = windows {
        text.push_str(w);
    }
    text
}

/// `n` evenly spaced breakpoints of axis `axis` over its shipped range.
fn even(axis: usize, n: usize) -> Vec<f64> {
    let (lo, hi) = [(-25.0, 40.0), (0.0, 1000.0), (0.0, 160.0), (0.0, 1.0)][axis];
    (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect()
}

/// 178⁴ ≈ 10⁹ points: refused at once, with the estimate and what to do,
/// and nothing written. (This build used to run on, for hours, with
/// neither an estimate nor a word.)
#[test]
fn table_build_refuses_a_grid_of_a_billion_points_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("huge.toml");
    std::fs::write(&grid, grid_with(|a| even(a, 178), None)).unwrap();
    let out = dir.path().join("huge.table");
    let (code, _, err, elapsed) = run_within(
        bin()
            .args(["table", "build", "--grid"])
            .arg(&grid)
            .arg("--out")
            .arg(&out),
        Duration::from_secs(30),
    );
    assert_eq!(code, Some(2), "{err}");
    for part in [
        "1,003,875,856 points",
        "5 windows",
        "2 radiant branches",
        "GB",
        "256 MiB",
        "fewer breakpoints",
    ] {
        assert!(err.contains(part), "`{part}` not in: {err}");
    }
    assert!(err.contains(" h on "), "the time estimate, in hours: {err}");
    assert!(!out.exists(), "nothing written");
    assert!(elapsed < Duration::from_secs(10), "refused after {elapsed:?}");
    // --force lifts the time limit, not the size a reader accepts.
    let (code, _, err, _) = run_within(
        bin()
            .args(["table", "build", "--force", "--grid"])
            .arg(&grid)
            .arg("--out")
            .arg(&out),
        Duration::from_secs(30),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("256 MiB") && !out.exists(), "{err}");
}

/// A small build prints its estimate first, and the estimated size is the
/// size of the file written, to the byte.
#[test]
fn table_build_prints_its_estimate_and_the_size_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("small.toml");
    let windows = "[[window]]\nname = \"B\"\npmv_min = -0.5\npmv_max = 0.5\n\n\
                   [[window]]\nname = \"paper\"\npmv_min = -1.0\npmv_max = 1.0\n";
    std::fs::write(&grid, grid_with(|a| even(a, [4, 3, 2, 2][a]), Some(windows))).unwrap();
    let out = dir.path().join("small.table");
    let (code, _, err, _) = run_within(
        bin()
            .args(["table", "build", "--grid"])
            .arg(&grid)
            .arg("--out")
            .arg(&out),
        Duration::from_secs(120),
    );
    assert_eq!(code, Some(0), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains("estimate:"))
        .unwrap_or_else(|| panic!("no estimate line in: {err}"));
    assert!(line.contains("48 points × 2 windows × 2 radiant branches"), "{line}");
    let bytes: u64 = line
        .split(" bytes")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .map(|s| s.replace(',', "").parse().unwrap())
        .unwrap_or_else(|| panic!("no byte count in: {line}"));
    assert_eq!(std::fs::metadata(&out).unwrap().len(), bytes, "{line}");
    assert!(line.contains("per point"), "how the time was estimated: {line}");
    // The new table has the permissions of any new file (it used to keep
    // its temporary file's 0600, unreadable for the daemon's own user).
    use std::os::unix::fs::PermissionsExt;
    let plain = dir.path().join("plain");
    std::fs::write(&plain, "").unwrap();
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&out), mode(&plain));
}

/// The paths of `curve`'s outputs are checked before the year is solved,
/// and the two files are written both or neither. This used to overwrite
/// the CSV with the TOML (`--out x.toml`, or the same path twice) and exit
/// 0, create `/dev/null.toml` for `--out /dev/null`, and leave the CSV
/// written when the TOML could not be (`--toml /dev/full`, exit 2).
#[test]
fn curve_checks_both_outputs_first_and_writes_both_or_neither() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let curve = |args: &[&std::ffi::OsStr]| {
        let mut c = bin();
        c.args(["curve", "--window", "B"]).args(args);
        run_within(&mut c, Duration::from_secs(300))
    };
    let p = |name: &str| d.join(name).into_os_string();
    let flag = |s: &str| std::ffi::OsString::from(s);
    let empty = |d: &Path| std::fs::read_dir(d).unwrap().count() == 0;

    // The TOML's derived name would be the CSV's own.
    let (code, _, err, t) = curve(&[&flag("--out"), &p("x.toml")]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--toml") && err.contains("x.toml"), "{err}");
    assert!(empty(d), "nothing written");
    assert!(t < Duration::from_secs(5), "checked before the year is solved: {t:?}");

    // The same file twice, also under another spelling.
    std::fs::create_dir(d.join("sub")).unwrap();
    for (a, b) in [("c", "c"), ("c.csv", "sub/../c.csv")] {
        let (code, _, err, _) = curve(&[&flag("--out"), &p(a), &flag("--toml"), &p(b)]);
        assert_eq!(code, Some(2), "{a} {b}: {err}");
        assert!(err.contains("same file"), "{err}");
    }
    std::fs::remove_dir(d.join("sub")).unwrap();
    assert!(empty(d), "nothing written");

    // A folder that does not exist.
    let (code, _, err, _) = curve(&[&flag("--out"), &p("no/such/c.csv")]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("does not exist"), "{err}");

    // A device: no name is derived from it.
    let sibling = Path::new("/dev/null.toml");
    let there_before = sibling.exists();
    let (code, _, err, _) = curve(&[&flag("--out"), &flag("/dev/null")]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--toml"), "{err}");
    assert!(there_before || !sibling.exists(), "no sibling of /dev/null");

    // A TOML that cannot be written: the CSV (here an older one) stays as
    // it was.
    std::fs::write(d.join("c.csv"), "older\n").unwrap();
    let (code, _, err, _) = curve(&[&flag("--out"), &p("c.csv"), &flag("--toml"), &flag("/dev/full")]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("/dev/full"), "{err}");
    assert_eq!(std::fs::read_to_string(d.join("c.csv")).unwrap(), "older\n");
    assert_eq!(std::fs::read_dir(d).unwrap().count(), 1, "no temporary file left");

    // The CSV to a device and the TOML to a file; then both to files.
    let (code, out, err, _) = curve(&[&flag("--out"), &flag("/dev/null"), &flag("--toml"), &p("f.toml")]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("/dev/null"), "{out}");
    assert!(
        std::fs::read_to_string(d.join("f.toml"))
            .unwrap()
            .contains("[fallback]")
    );
    let (code, _, err, _) = curve(&[&flag("--out"), &p("c.csv")]);
    assert_eq!(code, Some(0), "{err}");
    let csv = std::fs::read_to_string(d.join("c.csv")).unwrap();
    assert!(
        csv.starts_with("t_amb_c,heating_setpoint_c,cooling_setpoint_c"),
        "{csv}"
    );
    assert!(
        std::fs::read_to_string(d.join("c.toml"))
            .unwrap()
            .contains("[fallback]")
    );
    // Permissions as of any new file (the umask's), not a temporary file's.
    use std::os::unix::fs::PermissionsExt;
    let mode = |name: &str| std::fs::metadata(d.join(name)).unwrap().permissions().mode() & 0o777;
    std::fs::write(d.join("plain"), "").unwrap();
    assert_eq!((mode("c.csv"), mode("c.toml")), (mode("plain"), mode("plain")));
    std::fs::remove_file(d.join("plain")).unwrap();
    let names: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 3, "c.csv, c.toml, f.toml and nothing else: {names:?}");
}
