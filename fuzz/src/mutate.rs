//! The seeded mutator: byte-level edits (bit flips, bytes set, inserted, deleted, truncation),
//! line-level edits (deletion, duplication, swaps, reversal, blank lines, CRLF, a BOM) and
//! field-level edits (a field replaced by an extreme value from [`EXTREMES`], a 3 MB field,
//! non-UTF-8 bytes, a column dropped or added, a header name changed). Everything is drawn from
//! the case's own random generator, so a case is reproduced from its number alone.

use rand::Rng;
use rand::seq::IndexedRandom;

/// Values a field is replaced with: integer and float extremes, non-finite spellings, signed
/// zero, empty, numbers in other notations, quotes, separators.
pub const EXTREMES: &[&str] = &[
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "9007199254740993",
    "1000000001",
    "-1000000001",
    "1000000000",
    "2147483648",
    "4294967296",
    "1e18",
    "-1e18",
    "1e308",
    "1e309",
    "-1e309",
    "3.5e38",
    "1e39",
    "1e-300",
    "5e-324",
    "NaN",
    "nan",
    "-NaN",
    "inf",
    "-inf",
    "Infinity",
    "-0",
    "-0.0",
    "0",
    "-1",
    "1",
    "2",
    "3",
    "0.5",
    "25",
    "1000",
    "1001",
    "",
    " ",
    "0x1F",
    "1_000",
    "+5",
    ".5",
    "5.",
    "1e",
    "e5",
    "--1",
    "١٢",
    "１",
    "\"\"",
    "\"",
    "\"1\"",
    "\"1,2\"",
    "\0",
    "null",
    "true",
    "1;2",
    ";",
    ";;",
    "1.0;1.0",
    "2.0;6.0;10.0",
    "nan;inf",
    "1e300;-1e300",
    "train",
    "val",
    "test",
    "Car",
    "Truck",
];

/// Bytes worth setting or inserting.
const BYTES: &[u8] = &[
    0, 0xFF, 0x80, 0xC3, 0xED, b'\r', b'\n', b',', b'"', b' ', b'\t', b'-', b'.', b'e', b'9', b'0',
    b';',
];

/// Invalid UTF-8 sequences.
const NOT_UTF8: &[&[u8]] = &[
    b"\xFF",
    b"\xC3\x28",
    b"\xED\xA0\x80",
    b"\xF0\x28\x8C",
    b"\x80",
];

/// Size of the huge fields (3 MB).
pub const HUGE: usize = 3 << 20;

/// The most bytes one mutation adds by copying (a huge field goes only into smaller inputs).
const MAX_GROWTH: usize = 8 << 20;

fn lines(data: &[u8]) -> Vec<Vec<u8>> {
    data.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect()
}

fn join(lines: &[Vec<u8>]) -> Vec<u8> {
    lines.join(&b'\n')
}

/// The separator of a line: a comma if it holds one, else whitespace.
fn fields(line: &[u8]) -> (Vec<Vec<u8>>, u8) {
    if line.contains(&b',') {
        (
            line.split(|&b| b == b',').map(<[u8]>::to_vec).collect(),
            b',',
        )
    } else {
        (
            line.split(|&b| b == b' ' || b == b'\t')
                .filter(|f| !f.is_empty())
                .map(<[u8]>::to_vec)
                .collect(),
            b' ',
        )
    }
}

/// A line index: the header (line 0) one time in ten, else a data line.
fn pick_line(rng: &mut impl Rng, n: usize) -> usize {
    if n <= 1 || rng.random_bool(0.1) {
        0
    } else {
        rng.random_range(1..n)
    }
}

/// Applies `f` to field `k` of line `i` (both drawn), returning false if the data has no
/// fields.
fn edit_field(rng: &mut impl Rng, data: &mut Vec<u8>, f: impl FnOnce(&mut Vec<u8>)) -> bool {
    let mut ls = lines(data);
    let i = pick_line(rng, ls.len());
    let (mut fs, sep) = fields(&ls[i]);
    if fs.is_empty() {
        return false;
    }
    let k = rng.random_range(0..fs.len());
    f(&mut fs[k]);
    ls[i] = fs.join(&sep);
    *data = join(&ls);
    true
}

/// One mutation of `data`; returns its name.
pub fn mutate_once(rng: &mut impl Rng, data: &mut Vec<u8>) -> &'static str {
    let n = data.len();
    match rng.random_range(0..24u32) {
        0 if n > 0 => {
            let i = rng.random_range(0..n);
            data[i] ^= 1 << rng.random_range(0..8);
            "flip-bit"
        }
        1 if n > 0 => {
            let i = rng.random_range(0..n);
            data[i] = *BYTES.choose(rng).unwrap_or(&0);
            "set-byte"
        }
        2 => {
            let i = rng.random_range(0..=n);
            let k = rng.random_range(1..=8);
            let bytes: Vec<u8> = (0..k)
                .map(|_| {
                    if rng.random_bool(0.5) {
                        *BYTES.choose(rng).unwrap_or(&0)
                    } else {
                        rng.random()
                    }
                })
                .collect();
            data.splice(i..i, bytes);
            "insert-bytes"
        }
        3 if n > 0 => {
            let i = rng.random_range(0..n);
            let k = rng.random_range(1..=64).min(n - i);
            data.drain(i..i + k);
            "delete-bytes"
        }
        4 => {
            let keep = if n == 0 { 0 } else { rng.random_range(0..n) };
            data.truncate(keep);
            "truncate"
        }
        5 => {
            let mut ls = lines(data);
            let i = pick_line(rng, ls.len());
            ls.remove(i);
            *data = join(&ls);
            "delete-line"
        }
        6 => {
            let mut ls = lines(data);
            let i = pick_line(rng, ls.len());
            let j = if rng.random_bool(0.5) {
                i
            } else {
                rng.random_range(0..=ls.len())
            };
            let l = ls[i].clone();
            ls.insert(j.min(ls.len()), l);
            *data = join(&ls);
            "duplicate-line"
        }
        7 => {
            let mut ls = lines(data);
            if ls.len() > 2 {
                let i = rng.random_range(1..ls.len());
                let j = rng.random_range(1..ls.len());
                ls.swap(i, j);
            }
            *data = join(&ls);
            "swap-lines"
        }
        8 => {
            let mut ls = lines(data);
            if ls.len() > 2 {
                let last = if ls.last().is_some_and(|l| l.is_empty()) {
                    ls.len() - 1
                } else {
                    ls.len()
                };
                if last > 1 {
                    ls[1..last].reverse();
                }
            }
            *data = join(&ls);
            "reverse-lines"
        }
        9..=11 => {
            let v = EXTREMES.choose(rng).copied().unwrap_or("");
            if !edit_field(rng, data, |f| *f = v.as_bytes().to_vec()) {
                data.extend_from_slice(v.as_bytes());
            }
            "replace-field"
        }
        12 if n < MAX_GROWTH => {
            let fill: u8 = *[b'9', b'a', b' ', b'1'].choose(rng).unwrap_or(&b'9');
            let mut huge = vec![fill; HUGE];
            if fill == b'1' {
                huge[1] = b'.';
            }
            if !edit_field(rng, data, |f| *f = huge.clone()) {
                data.extend_from_slice(&huge);
            }
            "huge-field"
        }
        13 => {
            let bom: &[u8] = match rng.random_range(0..4) {
                0 => b"\xFF\xFE",
                1 => b"\xFE\xFF",
                _ => b"\xEF\xBB\xBF",
            };
            let i = if rng.random_bool(0.8) {
                0
            } else {
                rng.random_range(0..=n)
            };
            data.splice(i..i, bom.iter().copied());
            "bom"
        }
        14 => {
            if rng.random_bool(0.7) {
                let mut out = Vec::with_capacity(n + n / 20);
                for &b in data.iter() {
                    if b == b'\n' {
                        out.push(b'\r');
                    }
                    out.push(b);
                }
                *data = out;
            } else {
                let mut ls = lines(data);
                let i = pick_line(rng, ls.len());
                ls[i].push(b'\r');
                *data = join(&ls);
            }
            "crlf"
        }
        15 => {
            let mut ls = lines(data);
            let i = if rng.random_bool(0.5) {
                0
            } else {
                rng.random_range(0..=ls.len())
            };
            let blank: &[u8] = [&b""[..], b" ", b"\t", b"\r"]
                .choose(rng)
                .copied()
                .unwrap_or(b"");
            for _ in 0..rng.random_range(1..=3) {
                ls.insert(i.min(ls.len()), blank.to_vec());
            }
            *data = join(&ls);
            "blank-lines"
        }
        16 => {
            let bad = NOT_UTF8.choose(rng).copied().unwrap_or(b"\xFF");
            let at: f64 = rng.random();
            if !edit_field(rng, data, |f| {
                let i = ((f.len() as f64 * at) as usize).min(f.len());
                f.splice(i..i, bad.iter().copied());
            }) {
                data.extend_from_slice(bad);
            }
            "non-utf8"
        }
        17 => {
            let mut ls = lines(data);
            let k = rng.random_range(0..32usize);
            for l in &mut ls {
                let (mut fs, sep) = fields(l);
                if k < fs.len() {
                    fs.remove(k);
                    *l = fs.join(&sep);
                }
            }
            *data = join(&ls);
            "drop-column"
        }
        18 => {
            let mut ls = lines(data);
            let all = rng.random_bool(0.5);
            for (i, l) in ls.iter_mut().enumerate() {
                if !l.is_empty() && (all || i == 0) {
                    let sep = if l.contains(&b',') { b',' } else { b' ' };
                    l.push(sep);
                    l.extend_from_slice(if i == 0 { b"extra" } else { b"1" });
                }
            }
            *data = join(&ls);
            "add-column"
        }
        19 => {
            data.clear();
            "empty"
        }
        20 => {
            let mut ls = lines(data);
            if let Some(h) = ls.first_mut() {
                let (mut fs, sep) = fields(h);
                if !fs.is_empty() {
                    let k = rng.random_range(0..fs.len());
                    match rng.random_range(0..3) {
                        0 => fs[k].make_ascii_uppercase(),
                        1 => fs[k].make_ascii_lowercase(),
                        _ => fs[k].push(b'_'),
                    }
                    *h = fs.join(&sep);
                }
            }
            *data = join(&ls);
            "rename-header"
        }
        21 => {
            let mut ls = lines(data);
            let i = pick_line(rng, ls.len());
            let l = ls[i].clone();
            // At most 8 MB of copies.
            let times = rng
                .random_range(10..2000)
                .min(MAX_GROWTH / l.len().max(1))
                .max(1);
            for _ in 0..times {
                ls.insert(i, l.clone());
            }
            *data = join(&ls);
            "repeat-line"
        }
        22 => {
            let mut ls = lines(data);
            let i = pick_line(rng, ls.len());
            let (mut fs, sep) = fields(&ls[i]);
            if fs.len() > 1 {
                let a = rng.random_range(0..fs.len());
                let b = rng.random_range(0..fs.len());
                fs.swap(a, b);
                ls[i] = fs.join(&sep);
            }
            *data = join(&ls);
            "swap-fields"
        }
        _ => {
            // A numeric field nudged: a frame one step back or forward, a sign flipped.
            let delta: i64 = *[-2i64, -1, 1, 2, 1000, -1000].choose(rng).unwrap_or(&1);
            edit_field(rng, data, |f| {
                if let Some(v) = std::str::from_utf8(f)
                    .ok()
                    .and_then(|s| s.trim().parse::<i64>().ok())
                {
                    *f = (v.saturating_add(delta)).to_string().into_bytes();
                } else if f.first() == Some(&b'-') {
                    f.remove(0);
                } else {
                    f.insert(0, b'-');
                }
            });
            "nudge-number"
        }
    }
}

/// Applies 1 to 4 mutations (one in half of the cases) and returns their names.
pub fn mutate(rng: &mut impl Rng, data: &mut Vec<u8>) -> Vec<&'static str> {
    let k = match rng.random_range(0..20) {
        0..10 => 1,
        10..15 => 2,
        15..18 => 3,
        _ => 4,
    };
    (0..k).map(|_| mutate_once(rng, data)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_mutation_runs_and_the_same_seed_gives_the_same_bytes() {
        let seed = b"a,b,c\n1,2,3\n4,5,6\n7,8,9\n".to_vec();
        let mut names = std::collections::BTreeSet::new();
        for case in 0..800u64 {
            let run = || {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(case);
                let mut d = seed.clone();
                let n = mutate(&mut rng, &mut d);
                (d, n)
            };
            let (a, n) = run();
            let (b, _) = run();
            assert_eq!(a, b);
            names.extend(n);
        }
        assert_eq!(names.len(), 22, "{names:?}");
    }
}
