//! The MCAP log: what is recorded ([`state`]: the logged state, whose one table gives the
//! struct, the CSV columns and the protobuf fields; [`clearance`]; the Foxglove [`scene`]), how
//! it is encoded ([`wire`]: protobuf), written on a thread of its own ([`recorder`]) and read
//! back with every CRC checked ([`reading`]); served live to Foxglove while a run flies ([`live`]); a run's states and events kept in memory for
//! analysis ([`trace`]).

pub mod clearance;
mod handover;
pub mod layout;
pub mod live;
pub mod reading;
pub mod recorder;
pub mod scene;
pub mod state;
pub mod trace;
pub mod wire;
