//! "Did you mean …?" suggestions for misspelled keys and variant names.

/// Levenshtein edit distance between two strings (counted in Unicode scalar values).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate closest to `word`, if it is close enough to be a plausible misspelling
/// (edit distance at most 1 + a third of the word's length, or one is a prefix of the other).
pub fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = 1 + word.chars().count() / 3;
    candidates
        .into_iter()
        .map(|c| (edit_distance(&word.to_lowercase(), &c.to_lowercase()), c))
        .filter(|(d, c)| {
            *d <= limit || (word.len() >= 3 && (c.starts_with(word) || word.starts_with(*c)))
        })
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// Parses serde's and toml's "unknown field/variant" messages into the offending name and the
/// names that were expected.
///
/// Recognised forms: ``unknown field `x`, expected `a` or `b` `` (also `expected one of …`),
/// ``unknown variant `x`, expected …``, and toml's `unexpected keys in table: x, available keys: a, b`.
pub fn parse_unknown(message: &str) -> Option<(String, Vec<String>)> {
    let backticked = |s: &str| -> Vec<String> {
        s.split('`')
            .enumerate()
            .filter(|(i, _)| i % 2 == 1)
            .map(|(_, w)| w.to_string())
            .collect()
    };
    for lead in ["unknown field `", "unknown variant `"] {
        if let Some(pos) = message.find(lead) {
            let rest = &message[pos + lead.len()..];
            let end = rest.find('`')?;
            let word = rest[..end].to_string();
            let expected = backticked(&rest[end + 1..]);
            return Some((word, expected));
        }
    }
    if let Some(pos) = message.find("unexpected keys in table: ") {
        let rest = &message[pos + "unexpected keys in table: ".len()..];
        let (keys, avail) = rest.split_once(", available keys: ")?;
        let word = keys.split(", ").next()?.trim().to_string();
        let expected = avail.split(", ").map(|s| s.trim().to_string()).collect();
        return Some((word, expected));
    }
    None
}

/// A "did you mean" hint for an unknown-field or unknown-variant message, if a close match exists.
pub fn hint_for(message: &str) -> Option<String> {
    let (word, expected) = parse_unknown(message)?;
    let best = closest(&word, expected.iter().map(String::as_str))?;
    Some(format!("did you mean `{best}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("duration_s", "duration_s"), 0);
        assert_eq!(edit_distance("durtion_s", "duration_s"), 1);
    }

    #[test]
    fn suggests_only_near_matches() {
        let c = ["duration_s", "plant", "controller"];
        assert_eq!(closest("durations", c), Some("duration_s"));
        assert_eq!(closest("contoller", c), Some("controller"));
        assert_eq!(closest("zzz", c), None);
    }

    #[test]
    fn parses_serde_and_toml_messages() {
        let m = "unknown field `frequncy_hz`, expected `amplitude_m` or `frequency_hz`";
        assert_eq!(hint_for(m).as_deref(), Some("did you mean `frequency_hz`?"));
        let m = "unknown variant `arscrr`, expected one of `pd`, `ccc`, `arscr`";
        assert_eq!(hint_for(m).as_deref(), Some("did you mean `arscr`?"));
        let m = "unexpected keys in table: k3, available keys: k1, k2";
        assert!(hint_for(m).is_some());
        assert_eq!(hint_for("invalid type: string \"a\", expected f64"), None);
    }
}
