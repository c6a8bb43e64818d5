//! A flight's `report.html`: the station's own page, replaying the flight from data carried in
//! the file (its style, script, ticks and frames inline: it opens offline, from anywhere), with
//! the flight's summary on top. The report and the replay share every line of drawing code.

use crate::page;
use base64::Engine;
use serde_json::{json, Value};

/// The report of a flight described by `hello` (as the station's `/api/hello`): `summary` as
/// rows of (what, value with its unit), its `ticks` and its `frames` (each header's JSON
/// object and its JPEG).
pub fn report_html(
    title: &str,
    hello: &Value,
    summary: &[(String, String)],
    ticks: &[Value],
    frames: &[(Value, Vec<u8>)],
) -> String {
    let b64 = base64::engine::general_purpose::STANDARD;
    let frames: Vec<Value> = frames
        .iter()
        .map(|(h, jpeg)| json!({"header": h, "jpeg": b64.encode(jpeg)}))
        .collect();
    let mut hello = hello.clone();
    if let Some(o) = hello.as_object_mut() {
        o.insert("mode".into(), "report".into());
        o.insert("controls".into(), false.into());
    }
    let data = json!({
        "title": title,
        "hello": hello,
        "summary": summary,
        "ticks": ticks,
        "frames": frames,
    });
    // inside a script element, "</" would end it
    let data = data.to_string().replace("</", "<\\/");
    page::INDEX
        .replace(
            "<title>alight ground station</title>",
            &format!("<title>{}</title>", escape(title)),
        )
        .replace(
            "<link rel=\"stylesheet\" href=\"gcs.css\">",
            &format!("<style>\n{}</style>", page::STYLE),
        )
        .replace(
            "<script src=\"gcs.js\"></script>",
            &format!(
                "<script>window.ALIGHT_REPORT = {data};</script>\n<script>\n{}</script>",
                page::SCRIPT.replace("</script", "<\\/script")
            ),
        )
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

    #[test]
    fn the_report_carries_the_page_and_its_data_inline_and_nothing_ends_its_script_early() {
        let ticks = vec![json!({"time_s": 0.02, "note": "</script><b>"})];
        let frames = vec![(json!({"seq": 0, "time_s": 0.02}), vec![0xff, 0xd8, 0xff])];
        let rows = vec![("outcome".to_string(), "landed".to_string())];
        let html = report_html(
            "a <flight>",
            &json!({"vehicle": "vtol"}),
            &rows,
            &ticks,
            &frames,
        );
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
}
