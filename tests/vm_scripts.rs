//! The test-VM scripts (tests/vm/) where the build directory is not
//! `target/`: cargo's target dir comes from `CARGO_TARGET_DIR` (or a cargo
//! config), and what is missing is named. Runs the scripts on the host
//! without booting a VM.

use std::path::Path;
use std::process::{Command, Output};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `cargo ARGS` as the systemd VM's shim answers it, in `dir`.
fn shim(dir: &Path, target_dir: Option<&Path>, args: &[&str]) -> Output {
    let mut c = Command::new("sh");
    c.arg(format!("{ROOT}/tests/vm/systemd/cargo-shim"))
        .args(args)
        .current_dir(dir);
    match target_dir {
        Some(t) => c.env("CARGO_TARGET_DIR", t),
        None => c.env_remove("CARGO_TARGET_DIR"),
    };
    c.output().unwrap()
}

fn fake_build(target_dir: &Path) {
    let release = target_dir.join("release");
    std::fs::create_dir_all(&release).unwrap();
    let exe = release.join("hvac-setpoint");
    std::fs::write(&exe, "#!/bin/sh\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// The shim used to answer a missing build with "only 'cargo build
/// --release' is available here, not 'cargo build --release'", and looked
/// for it in target/ only.
#[test]
fn the_cargo_shim_names_what_is_missing_and_honours_cargo_target_dir() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    let out = shim(d, None, &["build", "--release"]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains("no target/release/hvac-setpoint"), "{t}");
    assert!(!t.contains("only 'cargo build --release' is available"), "{t}");

    let elsewhere = d.join("build-elsewhere");
    let out = shim(d, Some(&elsewhere), &["build", "--release"]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains(&format!("no {}/release/hvac-setpoint", elsewhere.display())) && t.contains("CARGO_TARGET_DIR"),
        "{t}"
    );

    fake_build(&elsewhere);
    let out = shim(d, Some(&elsewhere), &["build", "--release"]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(0), "{t}");
    assert!(
        t.contains(&format!("{}/release/hvac-setpoint", elsewhere.display())),
        "{t}"
    );

    fake_build(&d.join("target"));
    let out = shim(d, None, &["build", "--release"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));

    let out = shim(d, None, &["test", "--release"]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains("not 'cargo test --release'"), "{t}");
}

/// lib.sh's target dir is cargo's: CARGO_TARGET_DIR when set, else the
/// project's target/; the systemd VM's runner names the binary it misses
/// there (it used to look in target/ whatever CARGO_TARGET_DIR said).
#[test]
fn the_vm_scripts_find_the_build_in_cargos_target_dir() {
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = dir.path().join("t");
    let target_dir = |t: Option<&Path>| {
        let mut c = Command::new("bash");
        c.args(["-c", ". tests/vm/lib.sh && vm_target_dir"]).current_dir(ROOT);
        match t {
            Some(t) => c.env("CARGO_TARGET_DIR", t),
            None => c.env_remove("CARGO_TARGET_DIR"),
        };
        let out = c.output().unwrap();
        assert!(out.status.success(), "{}", text(&out));
        String::from_utf8(out.stdout).unwrap().trim_end().to_string()
    };
    assert_eq!(target_dir(Some(&elsewhere)), elsewhere.to_str().unwrap());
    assert_eq!(target_dir(None), format!("{ROOT}/target"));

    let out = Command::new("bash")
        .args(["tests/vm/run-systemd.sh", "/bin/true"])
        .current_dir(ROOT)
        .env("CARGO_TARGET_DIR", &elsewhere)
        .output()
        .unwrap();
    let t = text(&out);
    assert_eq!(out.status.code(), Some(2), "{t}");
    assert!(
        t.contains(&format!("no {}/release/hvac-setpoint", elsewhere.display())),
        "{t}"
    );
}
