//! FMU states: what fmi2GetFMUstate keeps and the byte format of fmi2SerializeFMUstate.
//!
//! A state holds everything a restored run needs to continue bit-identically: the simulation's
//! [`SimState`] entire (time, coordinates, held loads, integrator step and counters, cached
//! analyses), the parameters, inputs and experiment, and the FMI state-machine phase.
//!
//! Serialized layout (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | magic `MAGPIPE` + `\0` |
//! | 8..12 | format version (u32), currently [`VERSION`] |
//! | 12..20 | payload length (u64) |
//! | 20..28 | FNV-1a 64 checksum of the payload |
//! | 28.. | payload: postcard encoding of `(GUID, Snapshot)`, for MagPipePhysical `(PHYSICAL_GUID, Snapshot, PhysicalSide)` |
//!
//! MagPipe's states are the same bytes as before MagPipePhysical existed: its physical side is
//! no field of the encoded `Snapshot` but follows it, after MagPipePhysical's GUID.
//!
//! Decoding checks each of these before it looks at the payload, so a corrupt, truncated or
//! foreign buffer is an error, never undefined behaviour; a single changed byte always changes
//! the checksum (FNV-1a's steps are bijections of the running hash).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::data::{Experiment, InputRates, Inputs, Parameters, Phase};
use super::physical::PhysicalSide;
use super::variables::{GUID, PHYSICAL_GUID};
use crate::simulation::SimState;

/// The first bytes of every serialized MagPipe state.
pub const MAGIC: [u8; 8] = *b"MAGPIPE\0";
/// The format version of the header; a state of another version is refused. States of another
/// model description are refused by their GUID, which is a hash of it.
pub const VERSION: u32 = 8;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 28;

/// One FMU state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub phase: Phase,
    pub params: Parameters,
    pub inputs: Inputs,
    pub rates: InputRates,
    pub experiment: Experiment,
    pub time: f64,
    pub last_successful_time: f64,
    pub terminated: bool,
    /// The simulation state (None before the end of initialisation).
    pub sim: Option<SimState>,
    /// MagPipePhysical's pipe and flow speed (None for MagPipe); encoded after the rest.
    #[serde(skip)]
    pub physical: Option<PhysicalSide>,
}

/// Why a serialized state was rejected.
#[derive(Debug, Error)]
pub enum StateError {
    #[error("serialized FMU state too short: {len} bytes, the header alone has {HEADER_LEN}")]
    Truncated { len: usize },
    #[error("not a MagPipe FMU state (wrong magic bytes)")]
    Foreign,
    #[error("serialized FMU state has format version {found}; this FMU reads version {VERSION}")]
    Version { found: u32 },
    #[error("serialized FMU state declares {declared} payload bytes but {actual} follow the header (truncated or padded)")]
    Length { declared: u64, actual: usize },
    #[error("serialized FMU state is corrupt (checksum {found:#018x}, expected {expected:#018x})")]
    Checksum { found: u64, expected: u64 },
    #[error("serialized FMU state could not be decoded: {0}")]
    Malformed(String),
    #[error("serialized FMU state belongs to another model or version (GUID {0})")]
    OtherModel(String),
    #[error("invalid FMU state: {0}")]
    Invalid(String),
}

/// FNV-1a, 64 bit.
pub fn checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Serialize a state.
pub fn encode(snapshot: &Snapshot) -> Result<Vec<u8>, StateError> {
    let malformed = |e: postcard::Error| StateError::Malformed(e.to_string());
    let payload = match &snapshot.physical {
        None => postcard::to_stdvec(&(GUID, snapshot)).map_err(malformed)?,
        Some(side) => postcard::to_stdvec(&(PHYSICAL_GUID, snapshot, side)).map_err(malformed)?,
    };
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&checksum(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Check and decode a serialized state.
pub fn decode(bytes: &[u8]) -> Result<Snapshot, StateError> {
    if bytes.len() >= MAGIC.len() && bytes[..MAGIC.len()] != MAGIC {
        return Err(StateError::Foreign);
    }
    if bytes.len() < HEADER_LEN {
        return Err(StateError::Truncated { len: bytes.len() });
    }
    let word = |range: std::ops::Range<usize>| -> u64 { bytes[range].iter().rev().fold(0u64, |acc, &b| (acc << 8) | b as u64) };
    let version = word(8..12) as u32;
    if version != VERSION {
        return Err(StateError::Version { found: version });
    }
    let declared = word(12..20);
    let payload = &bytes[HEADER_LEN..];
    if declared != payload.len() as u64 {
        return Err(StateError::Length { declared, actual: payload.len() });
    }
    let expected = word(20..28);
    let found = checksum(payload);
    if found != expected {
        return Err(StateError::Checksum { found, expected });
    }
    // The GUID first: a state of another description may not even decode as this one's.
    let (guid, rest): (String, &[u8]) = postcard::take_from_bytes(payload).map_err(|e| StateError::Malformed(e.to_string()))?;
    if guid != GUID && guid != PHYSICAL_GUID {
        return Err(StateError::OtherModel(guid));
    }
    let (mut snapshot, mut rest): (Snapshot, &[u8]) = postcard::take_from_bytes(rest).map_err(|e| StateError::Malformed(e.to_string()))?;
    if guid == PHYSICAL_GUID {
        let (side, after): (PhysicalSide, &[u8]) = postcard::take_from_bytes(rest).map_err(|e| StateError::Malformed(e.to_string()))?;
        (snapshot.physical, rest) = (Some(side), after);
    }
    if !rest.is_empty() {
        return Err(StateError::Malformed(format!("{} trailing bytes", rest.len())));
    }
    Ok(snapshot)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Snapshot {
        Snapshot {
            phase: Phase::StepComplete,
            params: Parameters::default(),
            inputs: Inputs { v: 3.5, ..Inputs::default() },
            rates: InputRates::default(),
            experiment: Experiment::default(),
            time: 1.25,
            last_successful_time: 1.25,
            terminated: false,
            sim: None,
            physical: None,
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let s = sample();
        let bytes = encode(&s).unwrap();
        assert_eq!(&bytes[..8], b"MAGPIPE\0");
        assert_eq!(decode(&bytes).unwrap(), s);
    }

    /// MagPipePhysical's states carry the pipe after MagPipe's fields, under their own GUID.
    #[test]
    fn physical_round_trip_is_exact() {
        let mut side = PhysicalSide { u: 7.5, du_dt: 0.25, ..PhysicalSide::default() };
        side.pipe.length = 0.6;
        let s = Snapshot { physical: Some(side), ..sample() };
        let bytes = encode(&s).unwrap();
        assert_eq!(decode(&bytes).unwrap(), s);
        // MagPipe's part is MagPipe's encoding: the physical side follows it.
        let regular = encode(&sample()).unwrap();
        let (guid_len, physical_guid_len) = (GUID.len() + 1, PHYSICAL_GUID.len() + 1);
        let body = &regular[HEADER_LEN + guid_len..];
        assert_eq!(&bytes[HEADER_LEN + physical_guid_len..HEADER_LEN + physical_guid_len + body.len()], body);
        for n in 0..bytes.len() {
            assert!(decode(&bytes[..n]).is_err(), "truncation to {n} bytes accepted");
        }
    }

    #[test]
    fn every_single_byte_change_and_every_truncation_is_rejected() {
        let bytes = encode(&sample()).unwrap();
        for i in 0..bytes.len() {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut b = bytes.clone();
                b[i] ^= flip;
                assert!(decode(&b).is_err(), "byte {i} ^ {flip:#x} accepted");
            }
        }
        for n in 0..bytes.len() {
            assert!(decode(&bytes[..n]).is_err(), "truncation to {n} bytes accepted");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(decode(&longer), Err(StateError::Length { .. })));
    }

    #[test]
    fn foreign_and_other_model_buffers_are_rejected() {
        assert!(matches!(decode(b"PK\x03\x04 this is a zip file, not a state"), Err(StateError::Foreign)));
        assert!(matches!(decode(&[]), Err(StateError::Truncated { .. })));
        // A well-formed envelope from another model (other GUID).
        let payload = postcard::to_stdvec(&("{another-guid}", &sample())).unwrap();
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        b.extend_from_slice(&checksum(&payload).to_le_bytes());
        b.extend_from_slice(&payload);
        assert!(matches!(decode(&b), Err(StateError::OtherModel(g)) if g == "{another-guid}"));
        // A future version.
        let mut v2 = encode(&sample()).unwrap();
        v2[8] = (VERSION + 1) as u8;
        assert!(matches!(decode(&v2), Err(StateError::Version { found }) if found == VERSION + 1));
        // A correct checksum over garbage is still rejected by the decoder.
        let garbage = vec![0xffu8; 40];
        let mut g = MAGIC.to_vec();
        g.extend_from_slice(&VERSION.to_le_bytes());
        g.extend_from_slice(&(garbage.len() as u64).to_le_bytes());
        g.extend_from_slice(&checksum(&garbage).to_le_bytes());
        g.extend_from_slice(&garbage);
        assert!(matches!(decode(&g), Err(StateError::Malformed(_))));
    }
}
