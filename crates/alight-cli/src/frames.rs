//! Frame sources on the command line: image files, folders of them (their images in name order),
//! or `-` for a Y4M stream on standard input.

use alight_image::y4m::Y4mReader;
use alight_image::{GrayImage, ImageError};
use image::RgbImage;
use std::path::PathBuf;

/// What the detection subcommands write for each frame besides their line on standard output.
#[derive(clap::Args, Debug)]
pub struct Output {
    /// Write each frame with what was found drawn over it into this folder (the horizon and its
    /// inliers; the runway, its edge points and the horizon; the marker's outline, edge points
    /// and axes).
    #[arg(long)]
    pub overlay: Option<std::path::PathBuf>,
    /// Print one JSON object per frame (JSON Lines).
    #[arg(long)]
    pub json: bool,
}

/// One frame or the error reading it.
pub struct Frame<'a> {
    /// The file name, or the frame index of a stream.
    pub name: String,
    /// The pixels.
    pub image: &'a GrayImage,
    /// The colour pixels, when the input has colour (image files; a Y4M stream is read as luma).
    pub colour: Option<&'a RgbImage>,
}

/// Calls `f` on every frame of `inputs` in order, a folder's images in name order. Returns the
/// errors met (one line each, naming the input); frames after a bad file or folder are still
/// processed, a broken stream stops.
pub fn for_each_frame(
    inputs: &[PathBuf],
    mut f: impl FnMut(Frame<'_>) -> anyhow::Result<()>,
) -> anyhow::Result<Vec<String>> {
    let (files, mut errors) = files_of(inputs);
    for input in &files {
        if input.as_os_str() == "-" {
            let stdin = std::io::stdin();
            let mut reader = match Y4mReader::new(stdin.lock(), "-") {
                Ok(r) => r,
                Err(e) => {
                    errors.push(e.to_string());
                    continue;
                }
            };
            let mut buf = GrayImage::new(reader.width(), reader.height());
            loop {
                let index = reader.next_index();
                match reader.read_frame(&mut buf) {
                    Ok(true) => f(Frame {
                        name: index.to_string(),
                        image: &buf,
                        colour: None,
                    })?,
                    Ok(false) => break,
                    Err(e) => {
                        errors.push(e.to_string());
                        break;
                    }
                }
            }
        } else {
            match alight_image::io::read_frame(input) {
                Ok((image, colour)) => {
                    let name = input.file_name().map_or_else(
                        || input.display().to_string(),
                        |n| n.to_string_lossy().into_owned(),
                    );
                    f(Frame {
                        name,
                        image: &image,
                        colour: colour.as_ref(),
                    })?
                }
                Err(ImageError::Read { path, reason }) => errors.push(format!("{path}: {reason}")),
                Err(e) => errors.push(format!("{}: {e}", input.display())),
            }
        }
    }
    Ok(errors)
}

/// The inputs with each folder replaced by its images in name order, and the folders that could
/// not be listed or held none (one line each, naming the folder).
pub fn files_of(inputs: &[PathBuf]) -> (Vec<PathBuf>, Vec<String>) {
    let mut files = Vec::new();
    let mut errors = Vec::new();
    for input in inputs {
        if input.is_dir() {
            match alight_image::io::images_in(input) {
                Ok(paths) => files.extend(paths),
                Err(e) => errors.push(e.to_string()),
            }
        } else {
            files.push(input.clone());
        }
    }
    (files, errors)
}

/// Ends the run after every frame was handled: the bad inputs met, one line each on standard
/// error, and exit status 2 when there were any (the output of the good ones is already out).
pub fn finish(errors: &[String]) -> anyhow::Result<()> {
    if !errors.is_empty() {
        for e in errors {
            eprintln!("alight: {e}");
        }
        std::process::exit(2);
    }
    Ok(())
}
