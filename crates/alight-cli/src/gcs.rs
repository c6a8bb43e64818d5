//! `alight gcs --replay DIR`: a recorded flight served to the browser with a time slider (live
//! runs serve the same page with `--gcs`, see [`crate::station`]).

use crate::station::{read_recording, url, DEFAULT_LISTEN};
use alight_gcs::{Server, Station};
use anyhow::{Context, Result};
use clap::Args;
use serde_json::json;
use std::net::SocketAddr;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct GcsArgs {
    /// A flight's output folder (`alight simulate --out`) to replay: its `log.jsonl`, and its
    /// camera log (`camera/`: every fifth frame, or all of them with `--gcs` or `--record-camera`).
    #[arg(long, value_name = "DIR")]
    replay: PathBuf,
    /// Address to serve on; anything but loopback needs `--token`.
    #[arg(long, default_value = DEFAULT_LISTEN)]
    listen: SocketAddr,
    /// A token every request must carry (`http://ADDR/?token=T`).
    #[arg(long)]
    token: Option<String>,
}

pub fn run(a: &GcsArgs) -> Result<()> {
    if let Some(t) = &a.token {
        alight_gcs::check_token(t)?;
    }
    let recording = read_recording(&a.replay)?;
    let mut hello: serde_json::Value = match std::fs::read_to_string(a.replay.join("station.json"))
    {
        Ok(text) => serde_json::from_str(&text)
            .with_context(|| format!("{}", a.replay.join("station.json").display()))?,
        Err(_) => json!({}),
    };
    hello["what"] = json!(format!("replay of {}", a.replay.display()));
    let n = (recording.ticks.len(), recording.frames.len());
    let station = Station::replay(hello, recording, a.token.clone());
    let server = Server::start(station, a.listen)?;
    eprintln!(
        "alight: replaying {} ({} ticks, {} frames) at {}; Ctrl-C to stop",
        a.replay.display(),
        n.0,
        n.1,
        url(server.addr(), &a.token)
    );
    loop {
        std::thread::park();
    }
}
