//! What the front door keeps of a networked run while it runs, in constant memory: the
//! metrics (streamed through [`MetricsAccumulator`]), a digest of the applied torques' bits
//! (to compare with an offline run without keeping either), and the `--trace` CSV, written by a
//! thread of its own so the loop never waits for the disk.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use anyhow::Context as _;
use slidewire_controller::Reference;
use slidewire_plant::Vec2;
use slidewire_plant::agent::{PlantRecord, RecordSink};

use slidewire_sim::metrics::{Metrics, MetricsAccumulator};

/// Samples waiting for the trace writer; beyond, samples are dropped from the trace (counted
/// in [`PlantSink::trace_drops`]), never waited for. 2^16 samples: a minute at 1 kHz.
const TRACE_QUEUE: usize = 1 << 16;

/// The header of a `--trace` file.
pub const TRACE_HEADER: &str = "k,t_s,q1_rad,q2_rad,qdot1_rad_s,qdot2_rad_s,tau_cmd1_nm,tau_cmd2_nm,tau_applied1_nm,tau_applied2_nm,command_from_k,command_from_controller\n";

/// One `--trace` row, every float in shortest round-trip form (reading it back gives the
/// same bits); `command_from_k` and `command_from_controller` (16 hex digits, as the protocol
/// prints ids) are empty in a safe-torque period.
pub fn trace_row(r: &PlantRecord) -> String {
    format!(
        "{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{},{}\n",
        r.k,
        r.t_s,
        r.q[0],
        r.q[1],
        r.qdot[0],
        r.qdot[1],
        r.tau_cmd_nm[0],
        r.tau_cmd_nm[1],
        r.tau_applied_nm[0],
        r.tau_applied_nm[1],
        r.command_from_k.map_or_else(String::new, |k| k.to_string()),
        r.command_from_controller.map_or_else(String::new, slidewire_protocol::id_hex)
    )
}

/// FNV-1a over the bits of a sequence of torques: equal digests mean (barring a 2^-64 accident)
/// bit-identical sequences.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TorqueDigest {
    hash: u64,
    /// Torques digested.
    pub count: u64,
}

impl Default for TorqueDigest {
    fn default() -> Self {
        Self { hash: 0xcbf2_9ce4_8422_2325, count: 0 }
    }
}

impl TorqueDigest {
    /// Adds one torque.
    pub fn push(&mut self, tau: &Vec2) {
        for x in tau.iter() {
            for b in x.to_bits().to_le_bytes() {
                self.hash = (self.hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        self.count += 1;
    }
}

/// The trace file's writer thread.
struct TraceWriter {
    tx: Option<SyncSender<PlantRecord>>,
    thread: Option<JoinHandle<std::io::Result<u64>>>,
    path: PathBuf,
}

impl TraceWriter {
    fn create(path: &Path) -> anyhow::Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating the directory of --trace {}", path.display()))?;
        }
        let file = std::fs::File::create(path)
            .with_context(|| format!("creating --trace {}", path.display()))?;
        let (tx, rx): (_, Receiver<PlantRecord>) = sync_channel(TRACE_QUEUE);
        let thread = std::thread::Builder::new()
            .name("plant-trace".into())
            .spawn(move || {
                let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
                out.write_all(TRACE_HEADER.as_bytes())?;
                let mut rows = 0;
                for r in rx {
                    out.write_all(trace_row(&r).as_bytes())?;
                    rows += 1;
                }
                out.flush()?;
                Ok(rows)
            })
            .context("spawning the trace writer")?;
        Ok(Self { tx: Some(tx), thread: Some(thread), path: path.to_owned() })
    }

    /// Closes the queue and waits for the file; returns the rows written.
    fn finish(&mut self) -> anyhow::Result<u64> {
        drop(self.tx.take());
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Ok(rows))) => Ok(rows),
            Some(Ok(Err(e))) => {
                Err(e).with_context(|| format!("writing --trace {}", self.path.display()))
            }
            Some(Err(_)) => anyhow::bail!("the trace writer of {} panicked", self.path.display()),
            None => Ok(0),
        }
    }
}

/// Everything a plant run's samples give the front door, in constant memory.
pub struct PlantSink {
    reference: Reference,
    metrics: MetricsAccumulator,
    /// Digest of the applied torques.
    pub digest: TorqueDigest,
    /// The last sample's `k`.
    pub last_k: Option<u64>,
    trace: Option<TraceWriter>,
    /// Samples the trace writer could not keep up with (dropped from the trace, not the run).
    pub trace_drops: u64,
}

impl PlantSink {
    /// A sink measuring against `reference` with a settling tolerance, writing `trace` if given.
    pub fn new(
        reference: Reference,
        settling_tolerance_rad: f64,
        trace: Option<&Path>,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            reference,
            metrics: MetricsAccumulator::new(settling_tolerance_rad),
            digest: TorqueDigest::default(),
            last_k: None,
            trace: trace.map(TraceWriter::create).transpose()?,
            trace_drops: 0,
        })
    }

    /// The run's metrics, and what became of the trace: the rows written (closing the file), or
    /// why writing it failed. The metrics are the run's either way, so a full disk under the
    /// trace does not cost the run's report.
    pub fn finish(&mut self) -> (Metrics, anyhow::Result<Option<u64>>) {
        let rows = self.trace.as_mut().map(TraceWriter::finish).transpose();
        (self.metrics.clone().finish(), rows)
    }
}

impl RecordSink for PlantSink {
    fn record(&mut self, r: &PlantRecord) {
        let e: Vec2 = r.q - self.reference.sample(r.t_s).q;
        self.metrics.push(r.t_s, &e, &r.tau_applied_nm);
        self.digest.push(&r.tau_applied_nm);
        self.last_k = Some(r.k);
        if let Some(tx) = self.trace.as_ref().and_then(|t| t.tx.as_ref()) {
            match tx.try_send(*r) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    self.trace_drops += 1;
                }
            }
        }
    }
}
/// Metrics of a networked run, from the plant's records, with the same code as offline runs.
pub fn metrics_of(
    records: &[PlantRecord],
    scenario: &slidewire_sim::scenario::Scenario,
) -> Metrics {
    let mut acc = MetricsAccumulator::new(scenario.settling_tolerance_rad);
    for r in records {
        let e = r.q - scenario.reference.sample(r.t_s).q;
        acc.push(r.t_s, &e, &r.tau_applied_nm);
    }
    acc.finish()
}
