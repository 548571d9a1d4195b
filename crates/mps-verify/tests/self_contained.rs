//! The repository stands on its own: no tracked file cites a document
//! outside it, names a path of the machine it was written on, or refers to
//! a tracker entry by number instead of saying what it means.
//!
//! The method is `docs/method.md`; code, scenes and reports cite its
//! sections (`docs/method.md §N`). This test lists the tracked files with
//! `git ls-files` and fails, naming file:line, on
//!
//! - the upper-case word for the external brief (as a word: not part of a
//!   longer word such as the upper-case form of "spectral"; lower-case
//!   "spec", as in probe specs, is fine),
//! - the relative path of the shared folder next to the repository,
//! - absolute paths under the usual work and home directories,
//! - "issue" (any case, optionally plural) followed by a number.
//!
//! Binary files (any NUL byte, or not UTF-8) are skipped. The needles are
//! built from pieces so that this file does not match itself.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root (two levels above this crate).
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the workspace root exists")
}

/// The tracked files, relative to the workspace root.
fn tracked_files(root: &Path) -> Vec<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(root)
        .args(["ls-files", "-z"])
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "this test lists the tracked files with `git ls-files` and needs git on PATH \
                 and a git checkout of the repository ({e})"
            )
        });
    assert!(
        out.status.success(),
        "`git ls-files` failed in {} (not a git checkout?): {}",
        root.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
        .split(|&b| b == 0)
        .filter(|s| !s.is_empty())
        .map(|s| String::from_utf8_lossy(s).into_owned())
        .collect()
}

/// Whether `c` continues a word (so that a match inside a longer word is none).
fn word_char(c: Option<char>) -> bool {
    c.is_some_and(|c| c.is_ascii_alphanumeric())
}

/// The upper-case brief's name as a whole word in `line`.
fn cites_brief(line: &str, word: &str) -> bool {
    line.match_indices(word).any(|(at, _)| {
        let before = line[..at].chars().next_back();
        let after = line[at + word.len()..].chars().next();
        !word_char(before) && !word_char(after)
    })
}

/// "issue N", "issues N", "issue_N", "issue-N", "issue #N" in any case.
fn cites_issue(line: &str, word: &str) -> bool {
    let lower = line.to_ascii_lowercase();
    lower.match_indices(word).any(|(at, _)| {
        if word_char(lower[..at].chars().next_back()) {
            return false;
        }
        let rest = &lower[at + word.len()..];
        let rest = rest.strip_prefix('s').unwrap_or(rest);
        let Some(rest) = rest
            .strip_prefix(' ')
            .or_else(|| rest.strip_prefix('_'))
            .or_else(|| rest.strip_prefix('-'))
        else {
            return false;
        };
        let rest = rest.strip_prefix('#').unwrap_or(rest);
        rest.starts_with(|c: char| c.is_ascii_digit())
    })
}

/// What is wrong with `line`, if anything.
fn finding(line: &str) -> Option<&'static str> {
    let brief = ["SP", "EC"].concat();
    let shared = ["..", "/shared"].concat();
    let issue = ["iss", "ue"].concat();
    let absolute = [
        ["/wo", "rk/"].concat(),
        ["/ro", "ot/"].concat(),
        ["/ho", "me/"].concat(),
    ];
    if cites_brief(line, &brief) {
        Some("cites the external brief: cite docs/method.md §N or state the fact")
    } else if line.contains(&shared) {
        Some("points outside the repository")
    } else if absolute.iter().any(|a| line.contains(a.as_str())) {
        Some("absolute path of a machine: use a path relative to the repository")
    } else if cites_issue(line, &issue) {
        Some("refers to a tracker entry by number: say what it is")
    } else {
        None
    }
}

#[test]
fn the_matcher_finds_what_it_should_and_nothing_else() {
    let brief = ["SP", "EC"].concat();
    let hits = [
        format!("see {brief} §3 step 2"),
        format!("({brief}.md)"),
        format!("the {brief}'s default"),
        format!("{brief} alone"),
        ["`..", "/shared/x.md`"].concat(),
        ["out: /wo", "rk/main/target"].concat(),
        ["/ro", "ot/.cargo"].concat(),
        ["/ho", "me/user"].concat(),
        ["the dam break of iss", "ue 5"].concat(),
        ["Targets of Iss", "ue 5"].concat(),
        ["fn iss", "ue_12_regression()"].concat(),
        ["iss", "ues 2 and 5"].concat(),
        ["iss", "ue #7"].concat(),
    ];
    for h in &hits {
        assert!(finding(h).is_some(), "should be found: {h}");
    }
    let clean = [
        "docs/method.md §3.2".to_string(),
        "probe specs and ProbeSpec".to_string(),
        format!("{brief}TRAL radius"),
        "an issue of stability".to_string(),
        "issues seen and left".to_string(),
        "work/ and home/ directories, /tmp/x".to_string(),
        "target/verify-runs/full".to_string(),
        ["tiss", "ue 5"].concat(),
    ];
    for c in &clean {
        assert!(finding(c).is_none(), "should not be found: {c}");
    }
}

#[test]
fn tracked_files_cite_nothing_outside_the_repository() {
    let root = workspace_root();
    let files = tracked_files(&root);
    assert!(!files.is_empty(), "git ls-files listed no file");
    let own = "crates/mps-verify/tests/self_contained.rs";
    let mut found = Vec::new();
    for file in files.iter().filter(|f| f.as_str() != own) {
        // A tracked file deleted in the working tree has nothing to check.
        let Ok(bytes) = std::fs::read(root.join(file)) else {
            continue;
        };
        if bytes.contains(&0) {
            continue;
        }
        let Ok(text) = String::from_utf8(bytes) else {
            continue;
        };
        for (k, line) in text.lines().enumerate() {
            if let Some(why) = finding(line) {
                let shown: String = line.trim().chars().take(120).collect();
                found.push(format!("{file}:{}: {why}\n    {shown}", k + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "{} line(s) cite something outside the repository:\n{}",
        found.len(),
        found.join("\n")
    );
}
