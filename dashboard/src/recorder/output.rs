//! Where a recording goes ([`Output`]: a file, a file without footer, a running viewer), and
//! opening the Rerun stream for it ([`Recorder::create`]).

use std::path::{Path, PathBuf};

use super::{APPLICATION_ID, RecordError, Recorder, rerr};

/// Where a recording goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// An `.rrd` file (parent directories are created).
    File(PathBuf),
    /// An `.rrd` file without the footer: the file sink then keeps no per-chunk index in
    /// memory (which grows by a few hundred bytes per chunk, ≈ 60 MB per robot-hour at 1 kHz),
    /// for long runs. Readable as it is (`rerun`, the stream reader); `rerun rrd optimize`
    /// adds the footer afterwards.
    FileWithoutFooter(PathBuf),
    /// A running Rerun viewer, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    Viewer(String),
}

impl Output {
    /// The file or URL, for messages.
    pub fn describe(&self) -> String {
        match self {
            Self::File(p) | Self::FileWithoutFooter(p) => p.display().to_string(),
            Self::Viewer(u) => u.clone(),
        }
    }

    /// The file written, if any.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Self::File(p) | Self::FileWithoutFooter(p) => Some(p),
            Self::Viewer(_) => None,
        }
    }
}

impl Recorder {
    /// A recorder writing to `output`. `wall_timeline`: messages carry arrival times
    /// (networked).
    pub fn create(
        output: &Output,
        recording_name: &str,
        wall_timeline: bool,
    ) -> Result<Self, RecordError> {
        let builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(recording_name.to_owned());
        if let Some(dir) =
            output.path().and_then(|p| p.parent()).filter(|d| !d.as_os_str().is_empty())
        {
            std::fs::create_dir_all(dir)
                .map_err(|e| RecordError(format!("cannot create {}: {e}", dir.display())))?;
        }
        let rec = match output {
            Output::File(path) => builder
                .save(path)
                .map_err(|e| RecordError(format!("cannot create {}: {e}", path.display())))?,
            Output::FileWithoutFooter(path) => {
                let options = rerun::sink::FileSinkOptions { write_footer: false };
                let sink = rerun::sink::FileSink::with_options(path, options)
                    .map_err(|e| RecordError(format!("cannot create {}: {e}", path.display())))?;
                let rec = builder.buffered().map_err(rerr)?;
                rec.set_sink(Box::new(sink));
                rec
            }
            Output::Viewer(url) => builder
                .connect_grpc_opts(url.as_str())
                .map_err(|e| RecordError(format!("cannot connect to the viewer at {url}: {e}")))?,
        };
        Ok(Self::new(rec, wall_timeline))
    }
}
