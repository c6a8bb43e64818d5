//! A flight's `report.html`: the station's own page, replaying the flight from data carried in
//! the file (its style, script, ticks and frames inline: it opens offline, from anywhere), with
//! the flight's summary on top. The report and the replay share every line of drawing code.

use crate::page;
use base64::Engine;
use serde::Serialize;
use serde_json::Value;
use std::io::Write;

/// Writes the report of a flight described by `hello` (as the station's `/api/hello`) to `w`:
/// `summary` as rows of (what, value with its unit), its `ticks` and its `frames` (each
/// header's JSON object and its JPEG). The data is serialised straight into `w`: a flight's
/// ticks and frames are megabytes, and are not copied.
///
/// # Errors
/// The first error writing to `w`.
pub fn write_report(
    mut w: impl Write,
    title: &str,
    hello: &Value,
    summary: &[(String, String)],
    ticks: &[Value],
    frames: &[(Value, Vec<u8>)],
) -> std::io::Result<()> {
    let b64 = base64::engine::general_purpose::STANDARD;
    let mut hello = hello.clone();
    if let Some(o) = hello.as_object_mut() {
        o.insert("mode".into(), "report".into());
        o.insert("controls".into(), false.into());
    }
    let data = Data {
        title,
        hello: &hello,
        summary,
        ticks,
        frames: frames
            .iter()
            .map(|(header, jpeg)| FrameData {
                header,
                jpeg: b64.encode(jpeg),
            })
            .collect(),
    };
    let page = page::INDEX
        .replace(
            "<title>alight ground station</title>",
            &format!("<title>{}</title>", escape(title)),
        )
        .replace(
            "<link rel=\"stylesheet\" href=\"gcs.css\">",
            &format!("<style>\n{}</style>", page::STYLE),
        );
    let script = "<script src=\"gcs.js\"></script>";
    let (head, tail) = page.split_once(script).unwrap_or((&page, ""));
    w.write_all(head.as_bytes())?;
    w.write_all(b"<script>window.ALIGHT_REPORT = ")?;
    serde_json::to_writer(ScriptText::new(&mut w), &data)?;
    w.write_all(b";</script>\n<script>\n")?;
    w.write_all(page::SCRIPT.replace("</script", "<\\/script").as_bytes())?;
    w.write_all(b"</script>")?;
    w.write_all(tail.as_bytes())?;
    w.flush()
}

/// A writer of JSON inside a script element: each `</` becomes `<\/` (the same string to the
/// script), which would otherwise end the element.
struct ScriptText<W: Write> {
    inner: W,
    after_lt: bool,
}

impl<W: Write> ScriptText<W> {
    fn new(inner: W) -> Self {
        ScriptText {
            inner,
            after_lt: false,
        }
    }
}

impl<W: Write> Write for ScriptText<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut start = 0;
        let mut after_lt = self.after_lt;
        for (i, &b) in buf.iter().enumerate() {
            if b == b'/' && after_lt {
                self.inner.write_all(&buf[start..i])?;
                self.inner.write_all(b"\\")?;
                start = i;
            }
            after_lt = b == b'<';
        }
        self.inner.write_all(&buf[start..])?;
        self.after_lt = after_lt;
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The report's data, as the page's script reads it.
#[derive(Serialize)]
struct Data<'a> {
    title: &'a str,
    hello: &'a Value,
    summary: &'a [(String, String)],
    ticks: &'a [Value],
    frames: Vec<FrameData<'a>>,
}

/// A frame in the report: its header and its JPEG in base64.
#[derive(Serialize)]
struct FrameData<'a> {
    header: &'a Value,
    jpeg: String,
}

/// `s` with HTML's special characters escaped.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_report_carries_the_page_and_its_data_inline_and_nothing_ends_its_script_early() {
        let ticks = vec![json!({"time_s": 0.02, "note": "</script><b>"})];
        let frames = vec![(json!({"seq": 0, "time_s": 0.02}), vec![0xff, 0xd8, 0xff])];
        let rows = vec![("outcome".to_string(), "landed".to_string())];
        let mut html = Vec::new();
        write_report(
            &mut html,
            "a <flight>",
            &json!({"vehicle": "vtol"}),
            &rows,
            &ticks,
            &frames,
        )
        .unwrap();
        let html = String::from_utf8(html).unwrap();
        assert!(html.contains("<title>a &lt;flight&gt;</title>"));
        assert!(!html.contains("gcs.css") && !html.contains("src=\"gcs.js\""));
        assert!(html.contains(page::STYLE.lines().next().unwrap()));
        assert!(html.contains("function drawFrame"));
        // the data's one script element ends where it should
        let start = html.find("window.ALIGHT_REPORT = ").unwrap();
        let end = start + html[start..].find("</script>").unwrap();
        let data: Value = serde_json::from_str(
            html[start + "window.ALIGHT_REPORT = ".len()..end].trim_end_matches(';'),
        )
        .unwrap();
        assert_eq!(data["ticks"][0]["note"], "</script><b>");
        assert_eq!(data["frames"][0]["jpeg"], "/9j/");
        assert_eq!(data["hello"]["mode"], "report");
        assert_eq!(data["summary"][0][1], "landed");
    }

    #[test]
    fn script_text_escapes_every_end_tag_opener_however_the_text_is_split() {
        // the oracle: the whole text's `</` replaced at once
        let text = "a</b<</c/<x<//</";
        let want = text.replace("</", "<\\/");
        for cut in 0..=text.len() {
            for cut2 in cut..=text.len() {
                let mut out = Vec::new();
                let mut w = ScriptText::new(&mut out);
                w.write_all(&text.as_bytes()[..cut]).unwrap();
                w.write_all(&text.as_bytes()[cut..cut2]).unwrap();
                w.write_all(&text.as_bytes()[cut2..]).unwrap();
                assert_eq!(
                    String::from_utf8(out).unwrap(),
                    want,
                    "cut at {cut} and {cut2}"
                );
            }
        }
    }
}
