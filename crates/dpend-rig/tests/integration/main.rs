//! Integration tests of dpend-rig: the rig's model against an independent
//! formulation (the relative-coordinate block), conservation, the
//! reduction to the rigid model, and replays of synthetic and real logs
//! against references computed independently (`tests/data/rig_simulator.py`).

// Tests unwrap: a panic is how they fail.
#![allow(clippy::unwrap_used)]

mod common;
mod model;
mod replay;
