//! The daemon in this process (`run_with`) on channels, and the replay of its raw logs through
//! the same engine: what the daemon that wrote the logs must have sent.

use super::*;
use gyrofix::config::Config;
use gyrofix::daemon::clock::Clock;
use gyrofix::daemon::engine_task::emits;
use gyrofix::daemon::input::InputSource;
use gyrofix::daemon::output::{output_format, OutputSink, OutputSpec};
use gyrofix::daemon::Edges;
use gyrofix::engine::{Engine, OutputFormat};
use gyrofix::replay::LogMerge;
use gyrofix::sentence::format::SentenceBuf;
use std::path::Path;
use std::sync::Arc;

/// What a replay of the daemon's own raw logs gives, through the same engine.
pub struct Replay {
    /// The sentences an output in `fmt` would have written.
    pub sentences: Vec<String>,
    /// The correction of the last of them.
    pub last_correction: Option<f64>,
    /// The pairs the engine counted.
    pub pairs: u64,
}

/// Replays the raw logs in `dir` through a fresh engine on `cfg`, writing what it emits as an
/// output in `fmt` would: what the daemon that wrote the logs must have sent.
pub fn replay(cfg: &Config, fmt: &OutputFormat, dir: &Path) -> Replay {
    let mut merge = LogMerge::open(&logs(dir, "gyro"), &logs(dir, "attitude")).unwrap();
    let mut engine = Engine::new(&cfg.engine_params());
    let mut sentences = Vec::new();
    let mut last_correction = None;
    merge.for_each(|t, input, _, line| {
        if let Some(c) = engine.handle(t, input, line) {
            if emits(&c, cfg.policy.startup) {
                let mut b = SentenceBuf::default();
                c.format(fmt, &mut b);
                sentences.push(b.as_str().trim_end().to_string());
                last_correction = Some(c.correction);
            }
        }
    });
    Replay {
        sentences,
        last_correction,
        pairs: engine.stats().pairs,
    }
}

/// The format of a `kind = "stdout"` output with no options: what the in-process runs write.
pub fn stdout_format() -> OutputFormat {
    output_format(
        &Config::parse("[[output]]\nkind = \"stdout\"\n", Path::new("x"))
            .unwrap()
            .output[0],
    )
}

/// The daemon in this process (`run_with`) on channels in place of ptys, without signals or
/// systemd: what `instruments` send is read as the lines' bytes, each sentence of its one output
/// arrives on `out`, and `stop` ends the run; `edges` wires them, for `run_with`.
pub struct ChannelRun {
    pub instruments: Instruments,
    pub out: tokio::sync::mpsc::Receiver<Vec<u8>>,
    pub stop: tokio::sync::watch::Sender<bool>,
    pub edges: Edges,
}

/// The gyro and the attitude receiver of a [`ChannelRun`].
pub struct Instruments {
    pub gyro: tokio::sync::mpsc::Sender<Vec<u8>>,
    pub attitude: tokio::sync::mpsc::Sender<Vec<u8>>,
}

/// A runtime with two worker threads, as the daemon's own.
pub fn two_worker_runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

impl ChannelRun {
    /// On `clock`, with one output called `output` in [`stdout_format`] whose channel holds
    /// `out_capacity` sentences.
    pub fn new(clock: Arc<dyn Clock>, output: &str, out_capacity: usize) -> ChannelRun {
        let (gtx, grx) = tokio::sync::mpsc::channel(64);
        let (atx, arx) = tokio::sync::mpsc::channel(64);
        let (otx, orx) = tokio::sync::mpsc::channel(out_capacity);
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let edges = Edges {
            clock,
            gyro: Some(InputSource::Bytes(grx)),
            attitude: Some(InputSource::Bytes(arx)),
            outputs: Some(vec![OutputSpec {
                name: output.into(),
                sink: OutputSink::Channel(otx),
                format: stdout_format(),
                queue: 64,
            }]),
            signals: false,
            notify: false,
            stop: Some(stop_rx),
            ..Edges::default()
        };
        ChannelRun {
            instruments: Instruments {
                gyro: gtx,
                attitude: atx,
            },
            out: orx,
            stop: stop_tx,
            edges,
        }
    }
}

impl Instruments {
    /// Plays sentence `n` of a 20 Hz gyro following [`gyro_heading`] and, on every other one, the
    /// attitude record of a GPS heading [`TRUE_CORRECTION`] ahead of it (as [`Feeder`] does).
    pub async fn play(&self, n: usize) {
        let t = n as f64 / 20.0;
        let h = gyro_heading(t);
        self.gyro
            .send(format!("{}\r\n", hdt("HE", h)).into_bytes())
            .await
            .unwrap();
        if n % 2 == 0 {
            self.attitude
                .send(format!("{}\r\n", att(t, h + TRUE_CORRECTION)).into_bytes())
                .await
                .unwrap();
        }
    }
}
