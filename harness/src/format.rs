//! Number formatting for the Markdown tables.
//!
//! All of it goes through Rust's `{:.N}` / `{:.Ne}` formatting, which rounds the exact binary
//! value correctly (exact ties such as 0.125 → `0.12` go to even); the output is therefore the same on every platform, which the insta
//! snapshots of the convergence tables rely on.

use serde_json::Value;

/// The placeholder for a missing or non-numeric value.
pub const MISSING: &str = "—";

/// Scientific notation with `sig` significant digits and a two-digit signed exponent, as in
/// deal.II's convergence tables: `1.23e-04`.
pub fn sci(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return non_finite(x);
    }
    let sig = sig.max(1);
    let x = if x == 0.0 { 0.0 } else { x }; // no "-0"
    let s = format!("{:.*e}", sig - 1, x);
    let (mantissa, exp) = s.split_once('e').expect("`{:e}` always has an exponent");
    let exp: i32 = exp.parse().expect("`{:e}` exponent is an integer");
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{mantissa}e{sign}{:02}", exp.abs())
}

/// `sig` significant digits, fixed notation for moderate magnitudes (1e-3 ≤ |x| < 1e6),
/// scientific otherwise: `3.00`, `0.00781`, `1.23e-07`.
pub fn sig(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return non_finite(x);
    }
    let sig = sig.max(1);
    if x == 0.0 {
        return format!("{:.*}", sig - 1, 0.0);
    }
    // The exponent after rounding (9.996 → 1.00e1), so that the digit count is right.
    let s = format!("{:.*e}", sig - 1, x);
    let exp: i32 = s.split_once('e').map_or(0, |(_, e)| e.parse().unwrap_or(0));
    if !(-3..6).contains(&exp) {
        return sci(x, sig);
    }
    let decimals = (sig as i32 - 1 - exp).max(0) as usize;
    let out = format!("{:.*}", decimals, x);
    // Rounding can give "-0.00" for tiny negative values.
    if out.starts_with('-') && out[1..].chars().all(|c| c == '0' || c == '.') {
        out[1..].to_string()
    } else {
        out
    }
}

/// A duration in seconds with three significant digits and a fitting unit:
/// `12.3 µs`, `4.56 ms`, `1.23 s`, `250 s`.
pub fn time(seconds: f64) -> String {
    if !seconds.is_finite() {
        return non_finite(seconds);
    }
    let a = seconds.abs();
    if a == 0.0 {
        "0 s".to_string()
    } else if a < 1e-3 {
        format!("{} µs", sig(seconds * 1e6, 3))
    } else if a < 1.0 {
        format!("{} ms", sig(seconds * 1e3, 3))
    } else if a < 1000.0 {
        format!("{} s", sig(seconds, 3))
    } else {
        format!("{seconds:.0} s")
    }
}

/// A relative change as a signed percentage: `+10.0 %`, `-2.5 %`, `+0.0 %`.
pub fn percent(rel: f64) -> String {
    if !rel.is_finite() {
        return non_finite(rel);
    }
    let p = rel * 100.0;
    let digits = if p.abs() >= 100.0 { 0 } else { 1 };
    let s = format!("{:+.*}", digits, p);
    if s.trim_start_matches(['+', '-'])
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        format!("{:.*} %", digits, 0.0)
    } else {
        format!("{s} %")
    }
}

/// The spread of repeats, `(lo, hi)` relative to the median, as `−4…+9 %`.
pub fn spread(lo_hi: Option<(f64, f64)>) -> String {
    match lo_hi {
        Some((lo, hi)) => format!("{:+.0}…{:+.0} %", lo * 100.0, hi * 100.0),
        None => MISSING.to_string(),
    }
}

fn non_finite(x: f64) -> String {
    if x.is_nan() {
        "NaN".to_string()
    } else if x > 0.0 {
        "inf".to_string()
    } else {
        "-inf".to_string()
    }
}

/// How a table cell is to be shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An accuracy figure: scientific with the given significant digits.
    Error(usize),
    /// Seconds, shown with a unit.
    Time,
    /// Anything else: integers as they are, floats with the given significant digits.
    Plain(usize),
}

/// A JSON cell for a Markdown table.
pub fn cell(v: Option<&Value>, kind: Kind) -> String {
    let Some(v) = v else {
        return MISSING.to_string();
    };
    match (v, kind) {
        (Value::Null, _) => MISSING.to_string(),
        (Value::Number(n), Kind::Error(d)) => n.as_f64().map_or(MISSING.to_string(), |x| sci(x, d)),
        (Value::Number(n), Kind::Time) => n.as_f64().map_or(MISSING.to_string(), time),
        (Value::Number(n), Kind::Plain(d)) => {
            if n.is_i64() || n.is_u64() {
                n.to_string()
            } else {
                n.as_f64().map_or(MISSING.to_string(), |x| sig(x, d))
            }
        }
        (Value::String(s), _) => escape(s),
        (Value::Bool(b), _) => b.to_string(),
        (other, _) => escape(&other.to_string()),
    }
}

/// Escapes what would break a Markdown table cell.
pub fn escape(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The cells of a Markdown table line, split at the `|` that are not escaped (`\\|`).
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|');
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let mut out = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                out.last_mut().expect("non-empty").push_str("\\|");
                chars.next();
            }
            '|' => out.push(String::new()),
            c => out.last_mut().expect("non-empty").push(c),
        }
    }
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

/// Markdown text with every table's columns padded to a common width (in characters), for
/// a terminal; the text between tables is left as it is. Still valid Markdown.
pub fn align_tables(md: &str) -> String {
    let mut out = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        if !lines[i].starts_with('|') {
            out.push_str(lines[i]);
            out.push('\n');
            i += 1;
            continue;
        }
        let start = i;
        while i < lines.len() && lines[i].starts_with('|') {
            i += 1;
        }
        let rows: Vec<Vec<String>> = lines[start..i].iter().map(|l| cells(l)).collect();
        let is_rule = |r: &Vec<String>| {
            r.iter()
                .all(|c| !c.is_empty() && c.chars().all(|x| x == '-'))
        };
        let n = rows.iter().map(Vec::len).max().unwrap_or(0);
        let mut width = vec![3; n];
        for r in rows.iter().filter(|r| !is_rule(r)) {
            for (k, c) in r.iter().enumerate() {
                width[k] = width[k].max(c.chars().count());
            }
        }
        for r in &rows {
            let line: Vec<String> = (0..n)
                .map(|k| {
                    if is_rule(r) {
                        "-".repeat(width[k])
                    } else {
                        let c = r.get(k).map_or("", String::as_str);
                        format!("{c}{}", " ".repeat(width[k] - c.chars().count()))
                    }
                })
                .collect();
            out.push_str(&format!("| {} |\n", line.join(" | ")));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_aligned_text_kept() {
        let md = "# t\n\n| a | bb |\n|---|---|\n| 1.00e-03 | x\\|y |\n\ntext\n";
        assert_eq!(
            align_tables(md),
            "# t\n\n| a        | bb   |\n| -------- | ---- |\n| 1.00e-03 | x\\|y |\n\ntext\n"
        );
    }

    #[test]
    fn scientific() {
        assert_eq!(sci(1.234567e-4, 3), "1.23e-04");
        assert_eq!(sci(9.999e-5, 3), "1.00e-04");
        assert_eq!(sci(12345.0, 2), "1.2e+04");
        assert_eq!(sci(-0.0, 3), "0.00e+00");
        assert_eq!(sci(f64::NAN, 3), "NaN");
    }

    #[test]
    fn significant() {
        assert_eq!(sig(2.99872, 3), "3.00");
        assert_eq!(sig(9.996, 3), "10.0");
        assert_eq!(sig(0.0078125, 3), "0.00781");
        assert_eq!(sig(1.5e-7, 2), "1.5e-07");
        assert_eq!(sig(-0.0001, 2), "-1.0e-04");
        assert_eq!(sig(-0.004, 1), "-0.004");
        assert_eq!(sig(0.0, 3), "0.00");
    }

    #[test]
    fn times_and_percent() {
        assert_eq!(time(0.012345), "12.3 ms");
        assert_eq!(time(1.234), "1.23 s");
        assert_eq!(time(2.5e-5), "25.0 µs");
        assert_eq!(time(4321.0), "4321 s");
        assert_eq!(percent(0.1), "+10.0 %");
        assert_eq!(percent(-0.0001), "0.0 %");
        assert_eq!(percent(1.5), "+150 %");
        assert_eq!(spread(Some((-0.04, 0.09))), "-4…+9 %");
    }
}
