//! The Python side of the end-to-end tests on vcan0: which Python (a
//! venv with eclipse-zenoh, an independent Zenoh client, and cantools, an
//! independent DBC decoder; made by `tests/python/venv.sh`), and a child
//! process whose output lines are collected.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};

use super::ROOT;

/// The test venv's Python (eclipse-zenoh, cantools, python-can,
/// PsychroLib, ladybug-comfort) and where its name came from:
/// `HVAC_TEST_PYTHON`, else what the hook tests/vm/prepare.d/50-python-venv.sh
/// wrote to .cache/hvac-test-python (can-tests.sh run by hand), else the
/// one `tests/python/venv.sh` makes or finds in .cache/venv (a plain
/// `cargo test`; it needs PyPI the first time).
pub fn python() -> (PathBuf, &'static str) {
    if let Some(p) = std::env::var_os("HVAC_TEST_PYTHON").filter(|p| !p.is_empty()) {
        return (p.into(), "HVAC_TEST_PYTHON");
    }
    let file = Path::new(ROOT).join(".cache/hvac-test-python");
    if let Some(p) = std::fs::read_to_string(&file)
        .ok()
        .map(|t| t.trim().to_owned())
        .filter(|t| !t.is_empty())
    {
        return (p.into(), ".cache/hvac-test-python");
    }
    let out = Command::new("bash")
        .arg(Path::new(ROOT).join("tests/python/venv.sh"))
        .stderr(Stdio::inherit())
        .output()
        .expect("run tests/python/venv.sh");
    assert!(
        out.status.success(),
        "tests/python/venv.sh failed (it needs PyPI the first time); or set HVAC_TEST_PYTHON to a Python \
         with the packages it names"
    );
    (
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim()),
        "tests/python/venv.sh",
    )
}

/// A child process whose stdout lines are collected by a thread.
pub struct Collected {
    pub child: Child,
    pub lines: Arc<Mutex<Vec<String>>>,
    err: Arc<Mutex<Vec<String>>>,
}

impl Collected {
    pub fn spawn(cmd: &mut Command) -> std::io::Result<Collected> {
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn()?;
        let lines = Arc::new(Mutex::new(Vec::new()));
        let err = Arc::new(Mutex::new(Vec::new()));
        for (pipe, sink) in [
            (
                Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
                lines.clone(),
            ),
            (Box::new(child.stderr.take().unwrap()), err.clone()),
        ] {
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    sink.lock().unwrap().push(line);
                }
            });
        }
        Ok(Collected { child, lines, err })
    }

    pub fn stderr(&self) -> String {
        self.err.lock().unwrap().join("\n")
    }
}

impl Drop for Collected {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `tests/python/calibrate_least_squares.py`: scipy's least_squares on the
/// calibration's own residuals (`hvac-setpoint calibrate RECORD...
/// --residuals-stdin`) for the parameters `free`, within `bounds` (name →
/// (lower, upper) for every parameter, in `names` order). Its JSON answer
/// (`estimate`, `std_error` by name).
pub fn scipy_least_squares(
    record: &[std::ffi::OsString],
    names: &[&str],
    bounds: &[(f64, f64)],
    free: &[&str],
) -> serde_json::Value {
    use std::io::Write;
    let spec = serde_json::json!({ "names": names, "bounds": bounds });
    let (python, from) = python();
    let mut child = Command::new(&python)
        .arg(Path::new(ROOT).join("tests/python/calibrate_least_squares.py"))
        .arg(super::BIN)
        .args(record)
        .arg("--")
        .args(free)
        .current_dir(ROOT)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {} (from {from}): {e}", python.display()));
    child
        .stdin
        .take()
        .unwrap()
        .write_all(spec.to_string().as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}
