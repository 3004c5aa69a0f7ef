//! The vehicle shard of each raw line, `FNV-1a-64(id text) mod n`, found without parsing:
//! the id's text is what follows the line's first `"vehicle"` key (the characters of a string
//! id, the decimal digits of an integer id); a line the scan cannot read (escapes, odd forms)
//! is parsed for its id.

use super::Chunk;
use crate::stream::source::parse_line;
use crate::stream::state::fnv1a;

/// The lines of a chunk: where each ends and whose shard it is.
#[derive(Default)]
pub(super) struct Index {
    /// Number of the chunk's first line.
    pub(super) first: u64,
    /// Offset of each line's `\n` in the chunk.
    pub(super) ends: Vec<u32>,
    /// Each line's shard.
    pub(super) shards: Vec<u32>,
}

/// The vehicle shard of a raw line: `FNV-1a-64(id text) mod n`.
pub(super) struct Router {
    n: u64,
}

impl Router {
    pub(super) fn new(n: usize) -> Router {
        Router { n: n as u64 }
    }

    #[inline]
    pub(super) fn shard(&self, line: &[u8]) -> usize {
        let h = match id(line) {
            Some(Ok(id)) => fnv1a(id),
            Some(Err(())) | None => slow_id(line),
        };
        (h % self.n) as usize
    }

    /// Fills `index` with the lines of `chunk` and their shards.
    pub(super) fn route(&self, chunk: &Chunk, index: &mut Index) {
        index.first = chunk.first;
        index.ends.clear();
        index.shards.clear();
        let bytes = chunk.bytes();
        let mut start = 0;
        for end in memchr::memchr_iter(b'\n', bytes) {
            index.shards.push(self.shard(&bytes[start..end]) as u32);
            index.ends.push(end as u32);
            start = end + 1;
        }
    }
}

/// The id's text as written after the line's first `"vehicle"` and a colon (`Err` for a
/// string with escapes), found by a scan, no parse.
#[inline]
fn id(line: &[u8]) -> Option<Result<&[u8], ()>> {
    let rest = &line[after_key(line)?..];
    let rest = rest
        .trim_ascii_start()
        .strip_prefix(b":")?
        .trim_ascii_start();
    if let Some(s) = rest.strip_prefix(b"\"") {
        let j = s.iter().position(|&c| c == b'"' || c == b'\\')?;
        return Some(if s[j] == b'"' { Ok(&s[..j]) } else { Err(()) });
    }
    let digits = rest.iter().take_while(|b| b.is_ascii_digit()).count();
    (digits > 0).then(|| Ok(&rest[..digits]))
}

/// The offset just past the first `"vehicle"` of `line`: its quotes found eight bytes at a
/// time, each one checked.
#[inline]
fn after_key(line: &[u8]) -> Option<usize> {
    const KEY: &[u8] = b"\"vehicle\"";
    const ONES: u64 = 0x0101_0101_0101_0101;
    let is_key = |i: usize| line[i..].starts_with(KEY).then_some(i + KEY.len());
    let mut i = 0;
    while let Some(bytes) = line.get(i..i + 8) {
        let x = u64::from_le_bytes(bytes.try_into().expect("8 bytes")) ^ (ONES * u64::from(b'"'));
        // A high bit for each zero byte of `x` (and maybe for some bytes above one).
        let mut quotes = x.wrapping_sub(ONES) & !x & (ONES << 7);
        while quotes != 0 {
            let at = i + quotes.trailing_zeros() as usize / 8;
            if let Some(end) = is_key(at) {
                return Some(end);
            }
            quotes &= quotes - 1;
        }
        i += 8;
    }
    (i..line.len()).find_map(is_key)
}

/// The hash of the id as the parser reads it (escapes, odd spacing); 0 for a line that does
/// not parse (its error is reported by whichever worker gets it).
#[cold]
fn slow_id(line: &[u8]) -> u64 {
    let parsed = std::str::from_utf8(line)
        .ok()
        .and_then(|t| parse_line(t, 0, 1.0).ok().flatten());
    parsed.map_or(0, |s| fnv1a(s.vehicle.as_str().as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shard_is_the_hash_of_the_id_as_text() {
        let r = Router::new(7);
        let shard = |line: &[u8]| r.shard(line);
        let want = (fnv1a(b"31") % 7) as usize;
        assert_eq!(shard(br#"{"frame":1,"vehicle":31,"features":[]}"#), want);
        assert_eq!(shard(br#"{"vx":3,"vehicle" : "31","frame":1}"#), want);
        // Escapes and odd keys go through the parser.
        assert_eq!(
            shard(br#"{"vehicle":"3\u0031","frame":1,"features":[0,0,0,0,0]}"#),
            want
        );
        assert_eq!(shard(b"not json"), 0);
        // The key at every offset, also across and after the eight-byte steps.
        for pad in 0..20 {
            let line = format!(r#"{{"lon":{}1,"vehicle":31,"frame":1}}"#, "0".repeat(pad));
            assert_eq!(after_key(line.as_bytes()), Some(pad + 18), "{line}");
            assert_eq!(shard(line.as_bytes()), want, "{line}");
        }
        assert_eq!(after_key(br#"{"vehicles":1,"vehicle""#), Some(23));
        assert_eq!(after_key(br#"{"vehicl":1}"#), None);
    }
}
