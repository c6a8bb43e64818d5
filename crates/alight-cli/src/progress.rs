//! Progress bars on standard error, over frames and over runs.

/// A progress bar over `n` frames.
pub fn frames_bar(n: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// The campaign's progress bar.
pub fn runs_bar(runs: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(runs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "campaign [{bar:30}] {pos}/{len} runs, {elapsed_precise}, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// One flight's progress bar, in simulated seconds up to `max_time_s`, named `what`.
pub fn flight_bar(what: &'static str, max_time_s: f64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(max_time_s.ceil() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} s simulated, {elapsed_precise}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(what);
    bar
}

/// The line a flight ends with: simulated and wall time, their ratio, where its report is.
pub fn print_times(duration_s: f64, wall_s: f64, out: &std::path::Path) -> std::io::Result<()> {
    use std::io::Write;
    writeln!(
        std::io::stdout().lock(),
        "{duration_s:.1} s simulated in {wall_s:.1} s ({:.1}x real time); {}/report.html",
        duration_s / wall_s.max(1e-9),
        out.display()
    )
}
