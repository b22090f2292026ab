//! The README's installation steps (section "Installing under systemd")
//! are what the systemd test VM runs (`tests/vm/systemd/readme-install.sh`
//! extracts the block between `<!-- install: begin -->` and `<!-- install:
//! end -->` and runs it as written). Here, on the host: the block is there,
//! the extraction the VM uses gives exactly it, and every file it installs
//! exists for both a real `can0` and a bench `vcan0`.

use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn readme_block() -> String {
    let readme = std::fs::read_to_string(format!("{ROOT}/README.md")).unwrap();
    let start = readme
        .find("<!-- install: begin -->")
        .expect("install: begin marker in README.md");
    let end = readme
        .find("<!-- install: end -->")
        .expect("install: end marker in README.md");
    let block = &readme[start..end];
    let body: Vec<&str> = block
        .lines()
        .skip_while(|l| !l.starts_with("```sh"))
        .skip(1)
        .take_while(|l| !l.starts_with("```"))
        .collect();
    assert!(!body.is_empty(), "no ```sh block between the install markers");
    body.join("\n")
}

#[test]
fn the_vm_runs_exactly_the_readmes_install_steps() {
    let out = Command::new("bash")
        .current_dir(ROOT)
        .args(["tests/vm/systemd/readme-install.sh", "--print"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8(out.stdout).unwrap().trim_end(), readme_block());
}

#[test]
fn every_file_the_steps_install_exists() {
    let block = readme_block();
    assert!(block.contains("systemctl enable --now systemd-networkd hvac-setpoint"));
    let mut checked = 0;
    for line in block.lines().filter(|l| l.starts_with("install -m")) {
        let words: Vec<&str> = line.split_whitespace().collect();
        // install -m MODE SRC... DEST
        for src in &words[3..words.len() - 1] {
            if src.starts_with("target/") || src.starts_with("\"${CARGO_TARGET_DIR:-target}\"/") {
                continue; // the build's
            }
            for iface in ["can0", "vcan0"] {
                let src = src.replace("\"$IFACE\"", iface);
                if let Some(prefix) = src.strip_suffix(".*") {
                    let dir = Path::new(ROOT).join(Path::new(prefix).parent().unwrap());
                    let stem = Path::new(prefix).file_name().unwrap().to_str().unwrap().to_string();
                    let n = std::fs::read_dir(&dir)
                        .unwrap()
                        .filter(|e| {
                            let name = e.as_ref().unwrap().file_name().to_string_lossy().into_owned();
                            name.starts_with(&format!("{stem}."))
                        })
                        .count();
                    assert!(n >= 1, "{line}: nothing matches {src} for IFACE={iface}");
                } else {
                    assert!(Path::new(ROOT).join(&src).exists(), "{line}: no {src}");
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 10, "{checked} sources checked");
}
