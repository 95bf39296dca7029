//! An observer of a plant's telemetry: its own Zenoh session connected to the plant, reading
//! what an operator's tool would, with bounded waits.

use std::time::{Duration, Instant};

use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{Keys, PlantTelemetry, StateSample, decode};

/// Plant telemetry as a subscriber receives it.
pub type Samples =
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

/// A session subscribed to one robot's plant telemetry.
pub struct Observer {
    /// Its session (close it at the end of the test).
    pub session: zenoh::Session,
    /// The plant telemetry it receives.
    pub telemetry: Samples,
}

impl Observer {
    /// Connects to `endpoint` and subscribes to the plant telemetry of `keys`' robot.
    pub async fn connect(endpoint: &str, keys: &Keys) -> Self {
        let session = slidewire::harness::session::open_session(&SessionOptions::connecting([
            endpoint.to_owned(),
        ]))
        .await
        .unwrap();
        let telemetry = session.declare_subscriber(keys.plant_telemetry()).await.unwrap();
        Self { session, telemetry }
    }

    /// The next telemetry message (30 s at most).
    pub fn next(&self) -> PlantTelemetry {
        let s = self
            .telemetry
            .recv_timeout(Duration::from_secs(30))
            .unwrap()
            .expect("no plant telemetry for 30 s");
        decode::<PlantTelemetry>(&s.payload().to_bytes()).unwrap()
    }

    /// The first telemetry message (within 60 s) for which `f` holds.
    pub fn wait_for(&self, what: &str, f: &dyn Fn(&PlantTelemetry) -> bool) -> PlantTelemetry {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let t = self.next();
            if f(&t) {
                return t;
            }
            assert!(Instant::now() < deadline, "timed out waiting for {what}");
        }
    }

    /// Forgets what was received so far.
    pub fn drain(&self) {
        while let Ok(Some(_)) = self.telemetry.try_recv() {}
    }
}

/// The first state with `k` at least `k_min` that `states` (a subscriber of a robot's states)
/// receives, 60 s at most: a live state, as a forger on the bus copies it.
pub async fn live_state(states: &Samples, k_min: u64) -> StateSample {
    loop {
        let s = tokio::time::timeout(Duration::from_secs(60), states.recv_async())
            .await
            .expect("no state within 60 s")
            .unwrap();
        let s: StateSample = decode(&s.payload().to_bytes()).unwrap();
        if s.k >= k_min {
            return s;
        }
    }
}
