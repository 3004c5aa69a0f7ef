//! Partitioned subjects: which worker sees which vehicle.
//!
//! A vehicle's states go to subject `<prefix>.<p>` (prefix `spikelane.states` by default) with
//! `p = FNV-1a-64(id) mod P`: the 64-bit FNV-1a hash of the id's text (the characters of a
//! string id, the decimal digits of an integer id, so `31` and `"31"` agree), `P` the partition
//! count, [`DEFAULT_PARTITIONS`] unless both sides are given another. Producers and workers
//! compute it the same way ([`partition_of`]), so every state of a vehicle reaches the one
//! worker that owns its partition, in the order it was published (core NATS keeps one
//! publisher's order on a subject). A worker owns a [`Share`]: `--worker K/N` is the partitions
//! `p` with `p mod N = K`, `--partitions 0-3,9` a list. Partitions, not vehicles, move between
//! workers, so the vehicle → partition map never changes when workers come and go.

use crate::stream::state::fnv1a;
use anyhow::{Context, bail};

/// Partitions of the states, by default on both sides: up to 32 workers get within 12.5 % of
/// an even share (`docs/SCALING.md` sizes it for larger fleets).
pub const DEFAULT_PARTITIONS: u32 = 256;
/// Prefix of the input subjects, by default.
pub const DEFAULT_SUBJECT_IN: &str = "spikelane.states";
/// The output subject, by default.
pub const DEFAULT_SUBJECT_OUT: &str = "spikelane.updates";

/// The partition of vehicle `id` (its text, see the module docs) among `count`.
#[inline]
pub fn partition_of(id: &str, count: u32) -> u32 {
    (fnv1a(id.as_bytes()) % u64::from(count)) as u32
}

/// The subject of partition `p`: `<prefix>.<p>`.
pub fn subject(prefix: &str, p: u32) -> String {
    format!("{prefix}.{p}")
}

/// The partition a subject of `prefix` names, if it is one.
pub fn partition_of_subject(prefix: &str, subject: &str) -> Option<u32> {
    let rest = subject.strip_prefix(prefix)?.strip_prefix('.')?;
    rest.bytes()
        .all(|b| b.is_ascii_digit())
        .then(|| rest.parse().ok())
        .flatten()
}

/// The partitions a worker owns out of `count`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Share {
    pub count: u32,
    /// Ascending, distinct, each below `count`, at least one.
    pub owned: Vec<u32>,
}

impl Share {
    /// Worker `k` of `n`: the partitions `p` with `p mod n = k`.
    pub fn worker(k: u32, n: u32, count: u32) -> anyhow::Result<Share> {
        if n == 0 || k >= n {
            bail!("--worker {k}/{n}: expected K/N with 0 <= K < N");
        }
        if n > count {
            bail!("--worker {k}/{n}: {n} workers but only {count} partitions (--partition-count)");
        }
        Ok(Share {
            count,
            owned: (k..count).step_by(n as usize).collect(),
        })
    }

    /// The partitions of a list like `0-3,9` (ranges inclusive).
    pub fn list(text: &str, count: u32) -> anyhow::Result<Share> {
        let mut owned = Vec::new();
        for part in text.split(',').map(str::trim) {
            let number = |s: &str| -> anyhow::Result<u32> {
                s.trim().parse().with_context(|| {
                    format!("--partitions {text}: `{s}` is not a partition number")
                })
            };
            let (a, b) = match part.split_once('-') {
                Some((a, b)) => (number(a)?, number(b)?),
                None => (number(part)?, number(part)?),
            };
            if a > b || b >= count {
                bail!(
                    "--partitions {text}: `{part}` is not a range within 0-{}",
                    count - 1
                );
            }
            owned.extend(a..=b);
        }
        owned.sort_unstable();
        owned.dedup();
        Ok(Share { count, owned })
    }

    /// Whether partition `p` is this worker's.
    pub fn owns(&self, p: u32) -> bool {
        self.owned.binary_search(&p).is_ok()
    }

    /// The subjects of the owned partitions.
    pub fn subjects(&self, prefix: &str) -> Vec<String> {
        self.owned.iter().map(|&p| subject(prefix, p)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_partition_is_fnv1a_64_of_the_id_text_mod_p() {
        // FNV-1a-64 by its published definition, written out independently here.
        let reference = |s: &str| {
            s.bytes().fold(0xcbf29ce484222325u64, |h, b| {
                (h ^ u64::from(b)).wrapping_mul(0x100000001b3)
            })
        };
        assert_eq!(reference(""), 0xcbf29ce484222325);
        assert_eq!(reference("a"), 0xaf63dc4c8601ec8c);
        for id in ["31", "a", "vehicle-7", "é"] {
            assert_eq!(
                u64::from(partition_of(id, 256)),
                reference(id) % 256,
                "{id}"
            );
            assert_eq!(u64::from(partition_of(id, 3)), reference(id) % 3, "{id}");
        }
    }

    #[test]
    fn shares_cover_every_partition_once() {
        for n in [1, 2, 3, 7] {
            let mut all: Vec<u32> = (0..n)
                .flat_map(|k| Share::worker(k, n, 16).unwrap().owned)
                .collect();
            all.sort_unstable();
            assert_eq!(all, (0..16).collect::<Vec<_>>());
        }
        assert_eq!(Share::worker(1, 4, 16).unwrap().owned, [1, 5, 9, 13]);
        assert!(Share::worker(2, 2, 16).is_err());
        assert!(Share::worker(0, 17, 16).is_err());
        assert_eq!(Share::list("0-3, 9,2", 16).unwrap().owned, [0, 1, 2, 3, 9]);
        assert!(Share::list("3-1", 16).is_err());
        assert!(Share::list("16", 16).is_err());
        assert!(Share::list("x", 16).is_err());
        let s = Share::list("5", 8).unwrap();
        assert_eq!(s.subjects("spikelane.states"), ["spikelane.states.5"]);
        assert!(s.owns(5) && !s.owns(4));
    }

    #[test]
    fn subjects_name_their_partition() {
        let p = "spikelane.states";
        assert_eq!(partition_of_subject(p, "spikelane.states.17"), Some(17));
        assert_eq!(partition_of_subject(p, "spikelane.states.x"), None);
        assert_eq!(partition_of_subject(p, "spikelane.states.+1"), None);
        assert_eq!(partition_of_subject(p, "spikelane.states17"), None);
        assert_eq!(partition_of_subject(p, "other.17"), None);
    }
}
