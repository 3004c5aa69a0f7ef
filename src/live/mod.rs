//! The live demo's feed (`spikelane serve`, README "Live demo"): a stream's update records,
//! its vehicles' positions and its running figures turned into the events of a
//! [`spikelane_serve::Hub`], which serves them to the page and any other client as
//! Server-Sent Events at `GET /events`.
//!
//! Events (each one line of JSON):
//! - default type (`message`): an update record, byte for byte the line `spikelane stream`
//!   writes for it ([`crate::stream::record`]), one per update;
//! - `road` (sticky; a replay's recording starts): the lanes and markings of each roadway
//!   ([`road`]);
//! - `truth` (sticky): the recording's lane changes, `t_s` and `t_c` in seconds;
//! - `frame` (replays): every vehicle seen at one frame, `[name, lon, lat, label, alarm]`;
//! - `baselines` (replays with `--baseline`): per SNN update, the ESN's and LSTM's
//!   probabilities on the same window ([`baselines`]);
//! - `stats` (sticky, every 250 ms): the panel's figures ([`panel`]);
//! - `end` (sticky): the stream's summary, once it ends (`spikelane stream --json`'s);
//! - `dropped` (to one client only): how many events it lost by falling behind.

pub mod baselines;
pub mod decision;
pub mod feed;
pub mod panel;
pub mod road;

pub use feed::Feed;
