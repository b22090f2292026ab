//! No process words in what a user reads: the README, `CHANGELOG.md`,
//! `REFERENCES.md`, `docs/*.md`, every text file under `config/`, the
//! `--help` of the binary and of every subcommand (walked through the clap
//! command tree), their man pages, and the `summary.md` a quick study
//! with the climate study writes. Process words are what belongs to the
//! project's bookkeeping, not to the product: issue numbers ("issue 14",
//! "#11"), commit hashes, work-log notes ("this session's run", "at stop
//! 19"), and the names of tools that are not part of the project or its
//! documented dependencies (an external benchmarking tool). A failure
//! names the file (or the command's help) and the line.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::CommandFactory;
use hvac_setpoint::cli::Cli;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// One finding: where, and what matched which rule.
#[derive(Debug)]
struct Finding {
    rule: &'static str,
    found: String,
}

fn is_word(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

fn is_hex_lower(c: char) -> bool {
    c.is_ascii_digit() || ('a'..='f').contains(&c)
}

/// Byte offsets of every case-insensitive occurrence of `needle` in `hay`
/// (ASCII needle).
fn find_all_ci(hay: &str, needle: &str) -> Vec<usize> {
    let lower = hay.to_ascii_lowercase();
    let mut at = Vec::new();
    let mut from = 0;
    while let Some(i) = lower[from..].find(needle) {
        at.push(from + i);
        from += i + needle.len();
    }
    at
}

fn char_before(s: &str, i: usize) -> Option<char> {
    s[..i].chars().next_back()
}

/// `\bissues?\s*#?\d+`: "issue 14", "issue #11", "issues 6 and 12".
fn issue_number(line: &str) -> Option<String> {
    for i in find_all_ci(line, "issue") {
        if char_before(line, i).is_some_and(is_word) {
            continue;
        }
        let mut rest = &line[i + "issue".len()..];
        rest = rest.strip_prefix(['s', 'S']).unwrap_or(rest);
        let rest = rest.trim_start();
        let rest = rest.strip_prefix('#').unwrap_or(rest);
        if rest.starts_with(|c: char| c.is_ascii_digit()) {
            let end = line.len() - rest.len() + rest.find(|c: char| !c.is_ascii_digit()).unwrap_or(rest.len());
            return Some(line[i..end].to_string());
        }
    }
    None
}

/// `#\d{2,}\b` where it reads as an issue reference: after the start of
/// the line, a space or an opening bracket (so not a candump frame's
/// `ID#DATA`, a colour or a Markdown heading).
fn hash_number(line: &str) -> Option<String> {
    for (i, _) in line.match_indices('#') {
        if char_before(line, i).is_some_and(|c| !(c.is_whitespace() || "([{,;".contains(c))) {
            continue;
        }
        let digits: String = line[i + 1..].chars().take_while(|c| c.is_ascii_digit()).collect();
        let after = line[i + 1 + digits.len()..].chars().next();
        // summary.md ranks the sensitivities: "ranks #12".
        let rank = line[..i].trim_end().to_ascii_lowercase().ends_with("rank");
        let rank = rank || line[..i].trim_end().to_ascii_lowercase().ends_with("ranks");
        if digits.len() >= 2 && !after.is_some_and(is_word) && !rank {
            return Some(format!("#{digits}"));
        }
    }
    None
}

/// A lowercase hex token of 7–40 characters: after "commit", in
/// backticks, or standing alone with both a digit and a letter (the way
/// short commit hashes are quoted, "(c860f62: …)").
fn commit_hash(line: &str) -> Option<String> {
    let bytes: Vec<(usize, char)> = line.char_indices().collect();
    let mut k = 0;
    while k < bytes.len() {
        let (i, c) = bytes[k];
        if !is_hex_lower(c) || char_before(line, i).is_some_and(is_word) {
            k += 1;
            continue;
        }
        let mut j = k;
        while j < bytes.len() && is_hex_lower(bytes[j].1) {
            j += 1;
        }
        let end = bytes.get(j).map_or(line.len(), |b| b.0);
        let token = &line[i..end];
        let next = line[end..].chars().next();
        k = j.max(k + 1);
        if !(7..=40).contains(&token.len()) || next.is_some_and(is_word) {
            continue;
        }
        let before = line[..i].trim_end().to_ascii_lowercase();
        let after_commit = before.ends_with("commit") || before.ends_with("commits");
        let in_backticks = char_before(line, i) == Some('`') && next == Some('`');
        let mixed = token.chars().any(|c| c.is_ascii_digit()) && token.chars().any(|c| c.is_ascii_alphabetic());
        // A SHA-256 (64) is longer than 40; a hex literal has its 0x.
        let hex_literal = before.ends_with("0x");
        if !hex_literal && (after_commit || (mixed && (in_backticks || token.len() <= 12))) {
            return Some(token.to_string());
        }
    }
    None
}

/// Tools that are not part of the project or its documented dependencies,
/// and notes of the project's own work log, as they stood in earlier texts.
const PHRASES: &[(&str, &str)] = &[
    ("farm-", "a tool outside the project"),
    ("hyperfine", "a tool outside the project"),
    ("this session", "a work-log note"),
    ("earlier session", "a work-log note"),
    ("session that added", "a work-log note"),
    ("session's machine", "a work-log note"),
    ("clean-clone", "a work-log note"),
    ("added in stop", "a work-log note"),
    ("(wip)", "a work-log note"),
];

/// `\b(at|in|since|before|after|from) stop \d+`: a step of the work log,
/// not a bus stop.
fn work_log_stop(line: &str) -> Option<String> {
    for i in find_all_ci(line, "stop ") {
        let before = line[..i].trim_end().to_ascii_lowercase();
        let after = &line[i + "stop ".len()..];
        let prep = ["at", "in", "since", "before", "after", "from"]
            .iter()
            .any(|p| before.ends_with(p) && !char_before(&before, before.len() - p.len()).is_some_and(is_word));
        if prep && after.starts_with(|c: char| c.is_ascii_digit()) {
            return Some(line[i..].chars().take(8).collect());
        }
    }
    None
}

/// A rule: what it finds, and the matcher that returns the matched text.
type Rule = (&'static str, fn(&str) -> Option<String>);

fn findings(line: &str) -> Vec<Finding> {
    let mut out = Vec::new();
    let rules: [Rule; 4] = [
        ("an issue number", issue_number),
        ("an issue reference (#NN)", hash_number),
        ("a commit hash", commit_hash),
        ("a work-log step", work_log_stop),
    ];
    for (rule, f) in rules {
        if let Some(found) = f(line) {
            out.push(Finding { rule, found });
        }
    }
    let lower = line.to_ascii_lowercase();
    for (phrase, rule) in PHRASES {
        if lower.contains(phrase) {
            out.push(Finding {
                rule,
                found: (*phrase).to_string(),
            });
        }
    }
    out
}

/// Every finding of `text` as "`place`:LINE: rule `found`: the line".
fn scan(place: &str, text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        for f in findings(line) {
            let shown: String = line.trim().chars().take(160).collect();
            out.push(format!("{place}:{}: {} `{}`: {shown}", n + 1, f.rule, f.found));
        }
    }
    out
}

/// Findings left on purpose, each with its reason: (file, text found).
/// None today. Each entry must still be found (a stale one fails), so the
/// list only shrinks. (A comment of `config/grid.toml` changes
/// `lookup/default.table`, in which the grid file is embedded, and so the
/// `table.identity` every setpoint carries: rebuild the table with it.)
const LEFT_ON_PURPOSE: &[(&str, &str)] = &[];

fn is_left_on_purpose(finding: &str) -> bool {
    LEFT_ON_PURPOSE
        .iter()
        .any(|(file, text)| finding.starts_with(&format!("{file}:")) && finding.contains(&format!("`{text}`")))
}

fn assert_clean(what: &str, found: Vec<String>) {
    assert!(
        found.is_empty(),
        "process words in {what} (issue numbers, commit hashes, work-log notes, outside tools) — say what \
         the product does instead:\n{}",
        found.join("\n")
    );
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn rel(p: &Path) -> String {
    p.strip_prefix(ROOT).unwrap_or(p).display().to_string()
}

#[test]
fn the_rules_catch_what_they_are_for() {
    let bad = [
        "## Other climates, heat pumps and capacity (issue 14)",
        "the three as quoted in issue 14; primary sources not consulted",
        "as quoted in issues 6 and 12 (the standard text itself was not available)",
        "fixed in #11 and #123.",
        "the code before issue 10 (c860f62: p50 0.67–0.70 ms)",
        "holds what the code before wrote (commit 4715373)",
        "results bit for bit those of `bea0e4a`",
        "`farm-bench -n 10`, whole process",
        "timed with hyperfine",
        "from this session's clean-clone CI run",
        "On the machine of the session that added issues 12 and 14",
        "as measured at stop 19",
    ];
    for line in bad {
        assert!(!findings(line).is_empty(), "not caught: {line}");
    }
    let good = [
        "id 0x18FDC021, PGN 64960 (0xFDC0)",
        "(1705392000.000000) vcan0 18FEF517#0011223344556677",
        "## Tipping points at PMV ±0.5",
        "at every 5th stop, and at each block start",
        "the stop order is checked at every stop 2 s",
        "a source timestamp from the session's hybrid logical clock",
        "SHA-256 3f1c0a9e2b7d4c5f6e8a9b0c1d2e3f4a5b6c7d8e9f0a1b2c3d4e5f6a7b8c9d0e",
        "seed 20240116 (ChaCha8), 53,248 lines",
        "`tests/golden/` holds what the study writes",
        "the issues of a bus in service",
        "`accumulate`, `deadbeef` is a word",
        "Q_met ranks #12 (+0.9 %)",
    ];
    for line in good {
        let f = findings(line);
        assert!(f.is_empty(), "false alarm on {line:?}: {f:?}");
    }
}

#[test]
fn documents_have_no_process_words() {
    let mut paths = vec![
        PathBuf::from(ROOT).join("README.md"),
        PathBuf::from(ROOT).join("CHANGELOG.md"),
        PathBuf::from(ROOT).join("REFERENCES.md"),
    ];
    let mut docs = Vec::new();
    files_under(&Path::new(ROOT).join("docs"), &mut docs);
    let n_docs = docs.iter().filter(|p| p.extension().is_some_and(|e| e == "md")).count();
    assert!(n_docs >= 6, "docs/ has {n_docs} .md files");
    paths.extend(docs.into_iter().filter(|p| p.extension().is_some_and(|e| e == "md")));
    files_under(&Path::new(ROOT).join("config"), &mut paths);
    let mut found = Vec::new();
    let mut read = 0;
    for p in &paths {
        let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", rel(p)));
        // Text files only (every file under config/ is text today).
        let Ok(text) = String::from_utf8(bytes) else { continue };
        read += 1;
        found.extend(scan(&rel(p), &text));
    }
    assert!(read >= 20, "only {read} files read");
    for (file, text) in LEFT_ON_PURPOSE {
        assert!(
            found
                .iter()
                .any(|f| f.starts_with(&format!("{file}:")) && f.contains(&format!("`{text}`"))),
            "{file} no longer has {text:?}: remove it from LEFT_ON_PURPOSE"
        );
    }
    found.retain(|f| !is_left_on_purpose(f));
    assert_clean("the documents and config/", found);
}

/// Every command of the tree, depth first, with its full name.
fn commands(cmd: &clap::Command, prefix: &str, out: &mut Vec<(String, clap::Command)>) {
    let name = if prefix.is_empty() {
        cmd.get_name().to_string()
    } else {
        format!("{prefix} {}", cmd.get_name())
    };
    out.push((name.clone(), cmd.clone()));
    for sub in cmd.get_subcommands() {
        commands(sub, &name, out);
    }
}

#[test]
fn help_and_man_pages_have_no_process_words() {
    let mut root = Cli::command();
    root.build();
    let mut all = Vec::new();
    commands(&root, "", &mut all);
    assert!(all.len() >= 15, "{} commands", all.len());
    let mut found = Vec::new();
    for (name, mut cmd) in all {
        let help = cmd.render_long_help().to_string();
        assert!(!help.is_empty(), "{name}: empty help");
        found.extend(scan(&format!("`{name} --help`"), &help));
        let mut man = Vec::new();
        clap_mangen::Man::new(cmd).render(&mut man).unwrap();
        found.extend(scan(&format!("man page of `{name}`"), &String::from_utf8_lossy(&man)));
    }
    assert_clean("--help and the man pages", found);
}

#[test]
fn the_binarys_help_has_no_process_words() {
    let bin = env!("CARGO_BIN_EXE_hvac-setpoint");
    let mut found = Vec::new();
    for args in [
        vec!["--help"],
        vec!["study", "--help"],
        vec!["fleet", "--help"],
        vec!["table", "build", "--help"],
    ] {
        let o = Command::new(bin).args(&args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        found.extend(scan(
            &format!("`hvac-setpoint {}`", args.join(" ")),
            &String::from_utf8_lossy(&o.stdout),
        ));
    }
    assert_clean("the binary's --help", found);
}

#[test]
fn a_quick_studys_summary_has_no_process_words() {
    let out = std::env::temp_dir().join(format!("hvac-user-facing-text-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .current_dir(ROOT)
        .args(["study", "--quick", "--climates", "--no-progress", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for heading in ["## Headline numbers", "## What it saves", "## Climates", "## Sizing"] {
        assert!(md.contains(heading), "summary.md has no {heading:?}");
    }
    assert_clean("summary.md of `study --quick --climates`", scan("summary.md", &md));
    let _ = std::fs::remove_dir_all(&out);
}
