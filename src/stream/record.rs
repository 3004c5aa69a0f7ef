//! The update record: one JSON object per line, written by hand (`itoa`, `ryu`) into a byte
//! buffer, keys in this order:
//!
//! ```text
//! {"vehicle":"31","frame":349,"t":34.9,"p":[0.1,0.8,0.1],"label":"left",
//!  "ops":{"macs":120,"acs":31,"membrane_updates":288,"events":5},
//!  "energy_pj":{"cmos45-fp32":612.4,"cmos45-int8":48.3,"loihi":30001.0}}
//! ```
//!
//! `t` is the step's time in seconds rounded to 1 µs; `p` the probabilities of keep, left, right
//! (f32, shortest round-trip decimal: they read back bit for bit); `ops` the update's operation
//! counts; `energy_pj` its event-driven energy under each energy preset, keyed by preset name,
//! rounded to 0.001 pJ.
//!
//! The `ops` and `energy_pj` part depends on the counts only; it is formatted once per distinct
//! counts and kept in a small direct-mapped cache ([`TAIL_SLOTS`] entries per writer), which
//! also counts the updates of each entry for the statistics ([`RecordWriter::stats`]).

use super::summary::UpdateStats;
use super::{Update, UpdateCounts};
use spikelane_engine::EnergyPreset;

/// Entries of the cache of formatted counts.
pub const TAIL_SLOTS: usize = 1 << TAIL_BITS;
const TAIL_BITS: u32 = 10;

/// Formats updates (see the module docs).
#[derive(Debug, Clone)]
pub struct RecordWriter {
    presets: Vec<EnergyPreset>,
    /// `"name":` of each preset, escaped once.
    keys: Vec<Vec<u8>>,
    tails: Vec<Option<Tail>>,
    /// The last `t` written and its text (the vehicles of one step share it).
    time: (u64, Vec<u8>),
    /// Operations and energy of the updates whose tail has left the cache.
    stats: UpdateStats,
}

/// The formatted `ops` and `energy_pj` of some counts, the energies, and the updates written
/// with it since it entered the cache.
#[derive(Debug, Clone)]
struct Tail {
    counts: UpdateCounts,
    bytes: Vec<u8>,
    energy: Vec<f64>,
    updates: u64,
}

impl RecordWriter {
    /// A writer giving the energy under each of `presets`.
    pub fn new(presets: Vec<EnergyPreset>) -> RecordWriter {
        let keys = presets
            .iter()
            .map(|p| {
                let mut k = Vec::new();
                write_str(&mut k, &p.name);
                k.push(b':');
                k
            })
            .collect();
        let stats = UpdateStats::new(presets.iter().map(|p| p.name.as_str()));
        RecordWriter {
            presets,
            keys,
            tails: vec![None; TAIL_SLOTS],
            time: (f64::NAN.to_bits(), Vec::new()),
            stats,
        }
    }

    /// The operations and energy of every update written so far.
    pub fn stats(&self) -> UpdateStats {
        let mut stats = self.stats.clone();
        for t in self.tails.iter().flatten() {
            stats.record_n(&t.counts, &t.energy, t.updates);
        }
        stats
    }

    /// The presets' names, in the order of the energies.
    pub fn preset_names(&self) -> impl Iterator<Item = &str> {
        self.presets.iter().map(|p| p.name.as_str())
    }

    /// Appends the line of `u` for vehicle `name` to `out`.
    #[inline]
    pub fn write<K: ?Sized>(&mut self, out: &mut Vec<u8>, name: &str, u: &Update<'_, K>) {
        let mut int = itoa::Buffer::new();
        let mut float = ryu::Buffer::new();
        out.extend_from_slice(b"{\"vehicle\":");
        write_str(out, name);
        out.extend_from_slice(b",\"frame\":");
        out.extend_from_slice(int.format(u.frame).as_bytes());
        out.extend_from_slice(b",\"t\":");
        if self.time.0 != u.time_s.to_bits() {
            self.time.1.clear();
            write_fixed(&mut self.time.1, &mut int, u.time_s, 6);
            self.time.0 = u.time_s.to_bits();
        }
        out.extend_from_slice(&self.time.1);
        out.extend_from_slice(b",\"p\":[");
        for (i, p) in u.probs.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            out.extend_from_slice(float.format(*p).as_bytes());
        }
        out.extend_from_slice(b"],\"label\":\"");
        out.extend_from_slice(u.label.name().as_bytes());
        out.push(b'"');
        let tail = self.tail(&u.counts);
        tail.updates += 1;
        out.extend_from_slice(&tail.bytes);
    }

    /// The cached tail of `c`, formatted on a miss (the tail it replaces goes to the stats).
    #[inline]
    fn tail(&mut self, c: &UpdateCounts) -> &mut Tail {
        let mix = c.macs ^ c.acs.rotate_left(16) ^ c.membrane_updates.rotate_left(32);
        let h = (mix ^ c.events.rotate_left(48)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let slot = (h >> (64 - TAIL_BITS)) as usize;
        if self.tails[slot].as_ref().is_none_or(|t| t.counts != *c) {
            let new = self.format_tail(c);
            if let Some(old) = self.tails[slot].replace(new) {
                self.stats.record_n(&old.counts, &old.energy, old.updates);
            }
        }
        self.tails[slot].as_mut().expect("filled above")
    }

    #[cold]
    fn format_tail(&self, c: &UpdateCounts) -> Tail {
        let mut int = itoa::Buffer::new();
        let mut out = Vec::with_capacity(160);
        out.extend_from_slice(b",\"ops\":{\"macs\":");
        out.extend_from_slice(int.format(c.macs).as_bytes());
        out.extend_from_slice(b",\"acs\":");
        out.extend_from_slice(int.format(c.acs).as_bytes());
        out.extend_from_slice(b",\"membrane_updates\":");
        out.extend_from_slice(int.format(c.membrane_updates).as_bytes());
        out.extend_from_slice(b",\"events\":");
        out.extend_from_slice(int.format(c.events).as_bytes());
        out.extend_from_slice(b"},\"energy_pj\":{");
        let mut energy = Vec::with_capacity(self.presets.len());
        for (i, (p, key)) in self.presets.iter().zip(&self.keys).enumerate() {
            if i > 0 {
                out.push(b',');
            }
            out.extend_from_slice(key);
            let e = p.update_energy_pj(c);
            write_fixed(&mut out, &mut int, e, 3);
            energy.push(e);
        }
        out.extend_from_slice(b"}}\n");
        Tail {
            counts: *c,
            bytes: out,
            energy,
            updates: 0,
        }
    }
}

/// `v` rounded to `digits` decimals as a JSON number with at least one decimal (`35.0`,
/// `34.9`, `0.125`); shortest round trip (`ryu`) when `|v| × 10^digits` passes 9·10¹⁸, `null`
/// if not finite.
#[inline]
fn write_fixed(out: &mut Vec<u8>, int: &mut itoa::Buffer, v: f64, digits: u32) {
    let scale = 10u64.pow(digits);
    let scaled = (v.abs() * scale as f64).round();
    if !v.is_finite() {
        out.extend_from_slice(b"null");
        return;
    }
    if scaled >= 9e18 {
        out.extend_from_slice(ryu::Buffer::new().format_finite(v).as_bytes());
        return;
    }
    let scaled = scaled as u64;
    if v < 0.0 && scaled > 0 {
        out.push(b'-');
    }
    out.extend_from_slice(int.format(scaled / scale).as_bytes());
    out.push(b'.');
    let mut frac = scaled % scale;
    if frac == 0 {
        out.push(b'0');
        return;
    }
    let mut width = digits as usize;
    while frac.is_multiple_of(10) {
        frac /= 10;
        width -= 1;
    }
    let text = int.format(frac);
    out.extend(std::iter::repeat_n(b'0', width - text.len()));
    out.extend_from_slice(text.as_bytes());
}

/// `s` as a JSON string.
#[inline]
pub fn write_str(out: &mut Vec<u8>, s: &str) {
    out.push(b'"');
    let bytes = s.as_bytes();
    if !bytes.iter().any(|&b| b < 0x20 || b == b'"' || b == b'\\') {
        out.extend_from_slice(bytes);
    } else {
        for ch in s.chars() {
            match ch {
                '"' => out.extend_from_slice(b"\\\""),
                '\\' => out.extend_from_slice(b"\\\\"),
                '\n' => out.extend_from_slice(b"\\n"),
                '\r' => out.extend_from_slice(b"\\r"),
                '\t' => out.extend_from_slice(b"\\t"),
                c if (c as u32) < 0x20 => {
                    out.extend_from_slice(format!("\\u{:04x}", c as u32).as_bytes());
                }
                c => {
                    let mut b = [0; 4];
                    out.extend_from_slice(c.encode_utf8(&mut b).as_bytes());
                }
            }
        }
    }
    out.push(b'"');
}

#[cfg(test)]
mod tests {
    use super::*;
    use spikelane_datasets::Label;

    #[test]
    fn a_record_is_the_json_serde_reads_back() {
        let mut w = RecordWriter::new(EnergyPreset::builtins());
        let u = Update {
            vehicle: "x",
            frame: 349,
            step: 349,
            time_s: 349.0 * 0.1,
            probs: [0.1, 0.8, 0.1],
            label: Label::Left,
            counts: UpdateCounts {
                macs: 120,
                acs: 31,
                membrane_updates: 288,
                events: 5,
            },
        };
        let mut out = Vec::new();
        w.write(&mut out, "a \"b\"\n\u{1}é", &u);
        // The second time from the cache, the same line; both in the statistics.
        let mut again = Vec::new();
        w.write(&mut again, "a \"b\"\n\u{1}é", &u);
        assert_eq!(again, out);
        let stats = w.stats();
        assert_eq!(stats.ops().membrane_updates.mean, 288.0);
        let energy: Vec<f64> = EnergyPreset::builtins()
            .iter()
            .map(|p| stats.energy_pj()[&p.name].mean)
            .collect();
        assert_eq!(out.last(), Some(&b'\n'));
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["vehicle"], "a \"b\"\n\u{1}é");
        assert_eq!(v["frame"], 349);
        assert_eq!(v["t"], 34.9);
        for (x, digits, want) in [
            (35.0, 6, "35.0"),
            (0.0001234, 6, "0.000123"),
            (-2.5, 3, "-2.5"),
            (-0.0001, 3, "0.0"),
            (612.4125, 3, "612.413"),
            (f64::NAN, 3, "null"),
        ] {
            let mut b = Vec::new();
            write_fixed(&mut b, &mut itoa::Buffer::new(), x, digits);
            assert_eq!(std::str::from_utf8(&b).unwrap(), want, "{x}");
        }
        let p: Vec<f32> = serde_json::from_value(v["p"].clone()).unwrap();
        assert_eq!(p, u.probs);
        assert_eq!(v["label"], "left");
        assert_eq!(v["ops"]["membrane_updates"], 288);
        assert_eq!(v["ops"]["events"], 5);
        for (p, e) in EnergyPreset::builtins().iter().zip(&energy) {
            let written = v["energy_pj"][&p.name].as_f64().unwrap();
            assert!((written - e).abs() <= 5e-4, "{written} vs {e}");
            assert_eq!(*e, p.update_energy_pj(&u.counts));
        }
    }
}
