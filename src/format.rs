//! Numbers as people read them, in reports and figures: `14.8 M`, `8,197`, `0.016`,
//! `17.9 ms`, `100.0 %`.

/// `v` with 3 significant digits, no trailing zeros: `0.016`, `5.22`, `10`.
fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let decimals = (2 - v.abs().log10().floor() as i32).clamp(0, 9) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `v` with `decimals` decimals and thousands separators: `8,197.29`.
pub fn grouped(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let text = format!("{:.decimals$}", v.abs());
    let (int, frac) = text.split_at(text.find('.').unwrap_or(text.len()));
    let mut out = String::new();
    for (i, c) in int.chars().enumerate() {
        if i > 0 && (int.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    let sign = if v < 0.0 && text.bytes().any(|b| b.is_ascii_digit() && b != b'0') {
        "-"
    } else {
        ""
    };
    format!("{sign}{out}{frac}")
}

/// A count with thousands separators: `264,764`.
pub fn count(n: u64) -> String {
    grouped(n as f64, 0)
}

/// A number as people read it: `10 M` from 10⁶ up, `2,500` from 1,000, else 3 significant
/// digits.
pub fn human(v: f64) -> String {
    let a = v.abs();
    if a >= 1e6 {
        format!("{} M", sig3(v / 1e6))
    } else if a >= 1e3 {
        grouped(v, 0)
    } else {
        sig3(v)
    }
}

/// A duration in the unit that fits: `219 ns`, `77.0 µs`, `17.9 ms`, `1.2 s`.
pub fn duration_ns(ns: u64) -> String {
    let v = ns as f64;
    if ns < 1_000 {
        format!("{ns} ns")
    } else if ns < 1_000_000 {
        format!("{:.1} µs", v / 1e3)
    } else if ns < 1_000_000_000 {
        format!("{:.1} ms", v / 1e6)
    } else {
        format!("{:.1} s", v / 1e9)
    }
}

/// A fraction as a percentage with one decimal: `100.0 %`.
pub fn percent(fraction: f64) -> String {
    format!("{:.1} %", 100.0 * fraction)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_people_write_them() {
        let cases = [
            (10.0, "10"),
            (0.0, "0"),
            (0.25, "0.25"),
            (0.016, "0.016"),
            (5.221, "5.22"),
            (8197.29, "8,197"),
            (448_500.0, "448,500"),
            (10_000_000.0, "10 M"),
            (14_798_899.2, "14.8 M"),
            (-2500.0, "-2,500"),
        ];
        for (v, want) in cases {
            assert_eq!(human(v), want, "{v}");
        }
        assert_eq!(grouped(8197.2911, 2), "8,197.29");
        assert_eq!(grouped(14_798_899.2, 1), "14,798,899.2");
        assert_eq!(grouped(999.999, 2), "1,000.00");
        assert_eq!(grouped(-0.001, 2), "0.00");
        assert_eq!(grouped(-1234.5, 1), "-1,234.5");
        assert_eq!(count(264_764), "264,764");
        assert_eq!(count(42), "42");
    }

    #[test]
    fn durations_and_percentages() {
        assert_eq!(duration_ns(219), "219 ns");
        assert_eq!(duration_ns(76_991), "77.0 µs");
        assert_eq!(duration_ns(17_874_943), "17.9 ms");
        assert_eq!(duration_ns(1_234_000_000), "1.2 s");
        assert_eq!(percent(1.0), "100.0 %");
        assert_eq!(percent(0.78704), "78.7 %");
    }
}
