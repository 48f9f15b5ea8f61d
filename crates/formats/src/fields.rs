//! Splitting a text row into tab-separated fields, each trimmed: what
//! `line.split('\t').map(str::trim)` gives, into a reused vector.
//!
//! An ASCII row (every motion-capture table we read) is cut with one pass over its bytes;
//! `str::split` searches each tab with `memchr`, whose set-up costs more than the 8–16 bytes
//! of a number (the TRC reader spent a third of its time there). Other rows take
//! `str::split`. Both trim the same characters: for ASCII, those of `char::is_whitespace`
//! (space, \t, \n, \x0B, \x0C, \r).

/// Whether an ASCII byte is `char::is_whitespace`.
#[inline]
fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | 0x0B | 0x0C | b'\r')
}

/// `s` without leading and trailing [`is_space`] bytes (`s` ASCII).
#[inline]
fn trim_ascii_ws(s: &str) -> &str {
    let b = s.as_bytes();
    let mut a = 0;
    let mut e = b.len();
    while a < e && is_space(b[a]) {
        a += 1;
    }
    while e > a && is_space(b[e - 1]) {
        e -= 1;
    }
    &s[a..e]
}

/// Clears `out` and fills it with the tab-separated fields of `line`, each trimmed
/// (`line.split('\t').map(str::trim)`).
pub fn split_tabs_trimmed<'a>(line: &'a str, out: &mut Vec<&'a str>) {
    out.clear();
    if !line.is_ascii() {
        out.extend(line.split('\t').map(str::trim));
        return;
    }
    let b = line.as_bytes();
    let mut start = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\t' {
            // ASCII: every byte index is a char boundary
            out.push(trim_ascii_ws(&line[start..i]));
            start = i + 1;
        }
    }
    out.push(trim_ascii_ws(&line[start..]));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_fields_as_split_and_trim() {
        let rows = [
            "",
            "\t",
            "1\t2\t3",
            " 1 \t 2\t\t3 \r",
            "\t\tx\t",
            "a\u{0B}\tb\u{0C}\t c\n",
            "12.5\t-0.25e-3\t\t\t7",
            "ünïcode\t 1 \t\u{a0}2\u{a0}",
            "no tabs at all",
            "  ",
        ];
        let mut v = Vec::new();
        for r in rows {
            split_tabs_trimmed(r, &mut v);
            let want: Vec<&str> = r.split('\t').map(str::trim).collect();
            assert_eq!(v, want, "{r:?}");
        }
        // non-ASCII rows (the fallback) against fields written out by hand
        for (r, want) in [
            ("ünïcode\t 1 \t\u{a0}2\u{a0}", vec!["ünïcode", "1", "2"]),
            ("\u{2003}x\u{2003}\t\t é", vec!["x", "", "é"]),
        ] {
            split_tabs_trimmed(r, &mut v);
            assert_eq!(v, want, "{r:?}");
        }
        // every ASCII byte as a field's content
        for b in 0u8..128 {
            let s = format!("{}x{}\t{}", b as char, b as char, b as char);
            let mut v = Vec::new();
            split_tabs_trimmed(&s, &mut v);
            let want: Vec<&str> = s.split('\t').map(str::trim).collect();
            assert_eq!(v, want, "byte {b}");
        }
    }
}
