//! slidewire's networked harness: what runs agents and collects what they measure, shared by
//! the `slidewire` binary, the real-time sweep and the tests.
//!
//! | module | what |
//! |---|---|
//! | [`session`] | opening Zenoh sessions, signals, an agent's loop on its own thread, asking a controller its law |
//! | [`pair`] | a plant and a controller on loopback (optionally through the link emulator), a dashboard beside them |
//! | [`sink`] | streamed metrics, CSV trace and torque digest of a networked run |

pub mod pair;
pub mod session;
pub mod sink;
