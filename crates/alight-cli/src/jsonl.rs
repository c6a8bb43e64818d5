//! JSON Lines files (`truth.jsonl`, `labels.jsonl`, `log.jsonl`, `camera/frames.jsonl`): one
//! JSON value a line, blank lines skipped, each line named `FILE:LINE` in what is said of it.

use anyhow::{Context, Result};
use serde_json::Value;
use std::io::BufRead;
use std::path::Path;

/// The non-blank lines of `path`, unparsed, each with its place (`FILE:LINE`): for a reader that
/// parses only the lines it keeps.
pub fn lines(path: &Path) -> Result<Vec<(String, String)>> {
    let f = std::fs::File::open(path).with_context(|| format!("{}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in std::io::BufReader::new(f).lines().enumerate() {
        let at = format!("{}:{}", path.display(), i + 1);
        let line = line.with_context(|| at.clone())?;
        if !line.trim().is_empty() {
            out.push((at, line));
        }
    }
    Ok(out)
}

/// One line of [`lines`], parsed.
pub fn parse((at, line): &(String, String)) -> Result<Value> {
    serde_json::from_str(line).with_context(|| format!("{at}: not a JSON record"))
}

/// Every record of `path`, each with its place (`FILE:LINE`).
pub fn read(path: &Path) -> Result<Vec<(String, Value)>> {
    lines(path)?
        .into_iter()
        .map(|l| {
            let v = parse(&l)?;
            Ok((l.0, v))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_keep_their_line_numbers_past_blank_lines_and_a_bad_line_is_named() {
        let dir = std::env::temp_dir().join(format!("alight-jsonl-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.jsonl");
        std::fs::write(&good, "{\"a\": 1}\n\n  \n{\"a\": 2}\n").unwrap();
        let r = read(&good).unwrap();
        let places: Vec<&str> = r.iter().map(|(at, _)| at.as_str()).collect();
        let g = good.display();
        assert_eq!(places, [format!("{g}:1"), format!("{g}:4")]);
        assert_eq!(
            (r[0].1["a"].as_i64(), r[1].1["a"].as_i64()),
            (Some(1), Some(2))
        );
        let bad = dir.join("bad.jsonl");
        std::fs::write(&bad, "{\"a\": 1}\n{\"a\": \n").unwrap();
        let err = format!("{:#}", read(&bad).unwrap_err());
        assert!(
            err.starts_with(&format!("{}:2: not a JSON record", bad.display())),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
