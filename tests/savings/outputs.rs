//! The study's savings outputs: written, reproducible, and a bad
//! baselines file named.

use super::*;

#[test]
fn outputs_are_written_and_reproducible() {
    let (a, c) = (scratch("quick-a"), scratch("quick-b"));
    for d in [&a, &c] {
        let out = bin()
            .args(["study", "--quick", "--no-progress", "--out"])
            .arg(d)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    for f in [
        "baselines.csv",
        "baselines_monthly.csv",
        "side_by_side.csv",
        "pmv_windows.csv",
        "derived_curve.csv",
        "fig10_baselines.svg",
    ] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(c.join(f)).unwrap());
        assert!(!x.is_empty() && x == y, "{f} differs between two runs");
    }
    let svg = std::fs::read_to_string(a.join("fig10_baselines.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(doc.descendants().filter(|n| n.is_element()).count() > 200);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    let bl = s["baselines"].as_array().unwrap();
    assert_eq!(bl.len(), 5);
    for e in bl {
        assert!(e["name"].is_string() && e["source"].as_str().unwrap().len() > 20);
        let concepts = e["concepts"].as_array().unwrap();
        let names: Vec<&str> = concepts.iter().map(|c| c["concept"].as_str().unwrap()).collect();
        assert_eq!(names, ["PTC-AC", "PTC-AC+RH", "HP-AC", "HP-AC+RH"]);
        for c in concepts {
            for k in [
                "mean_power_w",
                "mean_ppd_pct",
                "saving_equal_ppd_pct",
                "saving_no_hour_worse_pct",
            ] {
                assert!(c[k].is_f64(), "{k} in {c}");
            }
        }
    }
    assert_eq!(s["comparison"]["window"], "B");
    let md = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(md.contains("What it saves against today's setpoint curves") && md.contains("UIC 553"));
    // --no-baselines leaves them out.
    let d = scratch("none");
    let out = bin()
        .args(["study", "--quick", "--no-progress", "--no-baselines", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(!d.join("baselines.csv").exists());
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert!(s.get("baselines").is_none());
}

#[test]
fn a_bad_baselines_file_is_named() {
    let d = scratch("bad");
    let text = std::fs::read_to_string(root().join("config/baselines.toml")).unwrap();
    let bad = d.join("mine.toml");
    std::fs::write(
        &bad,
        text.replacen("curve = [[0.0, 22.0, 22.0]]", "curve = [[0.0, 23.0, 22.0]]", 1),
    )
    .unwrap();
    let refused = |bad: &std::path::Path, says: &[&str]| {
        let out = bin()
            .args(["study", "--quick", "--no-progress", "--baselines"])
            .arg(bad)
            .arg("--out")
            .arg(d.join("o"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && says.iter().all(|w| err.contains(w)), "{err}");
    };
    refused(&bad, &["mine.toml", "baseline[1].curve[1]"]);
    std::fs::write(&bad, text.edit("window = \"B\"", "window = \"nope\"")).unwrap();
    refused(&bad, &["nope", "mine.toml"]);
}
