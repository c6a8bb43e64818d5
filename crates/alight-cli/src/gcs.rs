//! `alight gcs --replay DIR`: a recorded flight served to the browser with a time slider;
//! `alight gcs --attach URL`: a flight that serves its own station (`alight simulate --gcs`,
//! `alight fly --gcs`, see [`crate::station`]) served again, its browsers' controls sent to it.

use crate::station::{read_recording, url, DEFAULT_LISTEN};
use alight_gcs::relay::Upstream;
use alight_gcs::{Server, Station};
use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::json;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["replay", "attach"])))]
pub struct GcsArgs {
    /// A flight's output folder (`alight simulate --out`) to replay: its `log.jsonl`, and its
    /// camera log (`camera/`: every fifth frame, or all of them with `--gcs` or `--record-camera`).
    #[arg(long, value_name = "DIR")]
    replay: Option<PathBuf>,
    /// A running flight's station to serve again, as it printed its address
    /// (`http://127.0.0.1:8080/?token=T`): its telemetry, frames and events to this station's
    /// browsers, their controls to the flight; ends when the flight's station closes.
    #[arg(long, value_name = "URL")]
    attach: Option<String>,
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
    match (&a.replay, &a.attach) {
        (Some(dir), _) => replay(a, dir),
        (None, Some(url)) => attach(a, url),
        (None, None) => bail!("give --replay DIR or --attach URL"),
    }
}

fn replay(a: &GcsArgs, dir: &Path) -> Result<()> {
    let recording = read_recording(dir)?;
    let mut hello: serde_json::Value = match std::fs::read_to_string(dir.join("station.json")) {
        Ok(text) => serde_json::from_str(&text)
            .with_context(|| format!("{}", dir.join("station.json").display()))?,
        Err(_) => json!({}),
    };
    hello["what"] = json!(format!("replay of {}", dir.display()));
    let n = (recording.ticks.len(), recording.frames.len());
    let station = Station::replay(hello, recording, a.token.clone());
    let server = Server::start(station, a.listen)?;
    eprintln!(
        "alight: replaying {} ({} ticks, {} frames) at {}; Ctrl-C to stop",
        dir.display(),
        n.0,
        n.1,
        url(server.addr(), &a.token)
    );
    loop {
        std::thread::park();
    }
}

fn attach(a: &GcsArgs, from: &str) -> Result<()> {
    let upstream = Upstream::attach(from)?;
    let mut hello = upstream.hello().clone();
    let what = hello["what"].as_str().unwrap_or("a flight").to_string();
    hello["what"] = json!(format!("{what}, relayed"));
    let station = Station::live(hello, a.token.clone());
    let server = Server::start(station.clone(), a.listen)?;
    eprintln!(
        "alight: serving the flight at {from} again at {}; it ends with the flight",
        url(server.addr(), &a.token)
    );
    let stats = upstream.relay(&station)?;
    drop(server);
    eprintln!(
        "alight: the flight's station closed: {} messages relayed, {} controls sent ({} refused)",
        stats.relayed, stats.controls, stats.refused
    );
    Ok(())
}
