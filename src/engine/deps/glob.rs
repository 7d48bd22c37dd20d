//! Glob patterns of `deps:` entries, matched segment by segment against `/`-separated
//! relative names: `*` (any run of characters within a segment), `?` (one character),
//! `[abc]` / `[a-z]` / `[!a]` (one character of a class) and a whole segment `**` (any
//! number of segments, none included).

/// Whether `text` holds a glob character.
pub(crate) fn is_glob(text: &str) -> bool {
    text.contains(['*', '?', '['])
}

/// Whether the `/`-separated `name` matches the `/`-separated `pattern`.
pub(crate) fn matches(pattern: &str, name: &str) -> bool {
    let pat: Vec<&str> = pattern.split('/').filter(|s| !s.is_empty()).collect();
    let segs: Vec<&str> = name.split('/').filter(|s| !s.is_empty()).collect();
    match_segments(&pat, &segs)
}

fn match_segments(pat: &[&str], segs: &[&str]) -> bool {
    match pat.split_first() {
        None => segs.is_empty(),
        Some((&"**", rest)) => (0..=segs.len()).any(|skip| match_segments(rest, &segs[skip..])),
        Some((p, rest)) => segs.split_first().is_some_and(|(s, more)| {
            match_segment(p.as_bytes(), s.as_bytes()) && match_segments(rest, more)
        }),
    }
}

fn match_segment(p: &[u8], s: &[u8]) -> bool {
    match p.split_first() {
        None => s.is_empty(),
        Some((b'*', rest)) => (0..=s.len()).any(|k| match_segment(rest, &s[k..])),
        Some((b'?', rest)) => !s.is_empty() && match_segment(rest, &s[1..]),
        Some((b'[', rest)) => match (class(rest), s.split_first()) {
            (Some((hit, after)), Some((c, more))) => hit(*c) && match_segment(after, more),
            (None, Some((c, more))) => *c == b'[' && match_segment(rest, more),
            _ => false,
        },
        Some((c, rest)) => s.first() == Some(c) && match_segment(rest, &s[1..]),
    }
}

/// A character class after its `[`: a test and the pattern after its `]` (`None`: no `]`,
/// so the `[` is literal).
fn class(p: &[u8]) -> Option<(impl Fn(u8) -> bool + '_, &[u8])> {
    let (negate, body) = match p.first() {
        Some(b'!' | b'^') => (true, &p[1..]),
        _ => (false, p),
    };
    // A `]` right after the `[` (or `[!`) is a member, not the end.
    let end = body.iter().skip(1).position(|&c| c == b']')? + 1;
    let (members, after) = (&body[..end], &body[end + 1..]);
    let test = move |c: u8| {
        let mut i = 0;
        let mut hit = false;
        while i < members.len() {
            if i + 2 < members.len() && members[i + 1] == b'-' {
                hit |= (members[i]..=members[i + 2]).contains(&c);
                i += 3;
            } else {
                hit |= members[i] == c;
                i += 1;
            }
        }
        hit != negate
    };
    Some((test, after))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stars_stay_within_a_segment() {
        assert!(matches("data/*.csv", "data/a.csv"));
        assert!(!matches("data/*.csv", "data/sub/a.csv"));
        assert!(!matches("data/*.csv", "data/a.csvx"));
        assert!(matches("*", "train.py"));
    }

    #[test]
    fn double_stars_cross_segments() {
        assert!(matches("data/**/*.csv", "data/a.csv"));
        assert!(matches("data/**/*.csv", "data/x/y/a.csv"));
        assert!(matches("**", "a/b/c"));
        assert!(!matches("data/**/*.csv", "other/a.csv"));
    }

    #[test]
    fn classes_and_questions() {
        assert!(matches("run-?.sh", "run-1.sh"));
        assert!(!matches("run-?.sh", "run-10.sh"));
        assert!(matches("cfg-[ab].yaml", "cfg-b.yaml"));
        assert!(!matches("cfg-[!ab].yaml", "cfg-b.yaml"));
        assert!(matches("v[0-9].txt", "v7.txt"));
        assert!(
            matches("odd[.txt", "odd[.txt"),
            "an unclosed `[` is literal"
        );
        assert!(is_glob("a/*.csv") && !is_glob("a/b.csv"));
    }
}
