//! Finding a field of a scenario in its TOML source: dotted paths such as
//! `controller.arscr.xi_min[2]` or `disturbances[1].amplitude_n` resolved to byte spans.

use std::ops::Range;

use toml::de::{DeTable, DeValue};

/// One step of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index (0-based).
    Index(usize),
}

/// Splits a dotted path with optional indices (`a.b[2].c`) into segments.
pub fn parse_path(path: &str) -> Vec<Seg> {
    let mut segs = Vec::new();
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let mut rest = part;
        if let Some(open) = rest.find('[') {
            let key = &rest[..open];
            if !key.is_empty() {
                segs.push(Seg::Key(key.to_string()));
            }
            rest = &rest[open..];
            while let Some(stripped) = rest.strip_prefix('[') {
                let close = stripped.find(']').unwrap_or(stripped.len());
                if let Ok(i) = stripped[..close].parse() {
                    segs.push(Seg::Index(i));
                }
                rest = stripped.get(close + 1..).unwrap_or("");
            }
        } else {
            segs.push(Seg::Key(rest.to_string()));
        }
    }
    segs
}

/// Where a path points in the source.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Located {
    /// Byte span of the value (or of the deepest ancestor that exists in the file).
    pub span: Range<usize>,
    /// True when the whole path exists in the file; false when the value came from a default
    /// and `span` points at the nearest enclosing table or key that the file does contain.
    pub exact: bool,
}

/// Resolves `path` in the TOML `source`. Returns `None` when the source does not parse or not
/// even the first segment of the path is in the file.
pub fn locate(source: &str, path: &str) -> Option<Located> {
    let doc = DeTable::parse(source).ok()?;
    let segs = parse_path(path);
    let root = DeValue::Table(doc.into_inner());
    let mut cur = &root;
    let mut span: Option<Range<usize>> = None;
    for seg in &segs {
        let next = match seg {
            Seg::Key(k) => cur.get(k.as_str()),
            Seg::Index(i) => cur.get(*i),
        };
        match next {
            Some(v) => {
                span = Some(v.span());
                cur = v.get_ref();
            }
            None => {
                return span.map(|s| Located {
                    span: s,
                    exact: false,
                })
            }
        }
    }
    span.map(|s| Located {
        span: s,
        exact: true,
    })
}

/// The keys present in the table at `path` (empty path = the document root), in file order of
/// their spans, each with its span.
pub fn keys_at(source: &str, path: &str) -> Vec<(String, Range<usize>)> {
    let Ok(doc) = DeTable::parse(source) else {
        return Vec::new();
    };
    let root = DeValue::Table(doc.into_inner());
    let mut cur = &root;
    for seg in parse_path(path) {
        let next = match &seg {
            Seg::Key(k) => cur.get(k.as_str()),
            Seg::Index(i) => cur.get(*i),
        };
        match next {
            Some(v) => cur = v.get_ref(),
            None => return Vec::new(),
        }
    }
    let mut keys: Vec<(String, Range<usize>)> = match cur {
        DeValue::Table(t) => t
            .iter()
            .map(|(k, _)| (k.get_ref().to_string(), k.span()))
            .collect(),
        _ => Vec::new(),
    };
    keys.sort_by_key(|(_, s)| s.start);
    keys
}

/// The dotted path of the innermost value whose span contains byte `offset` (e.g.
/// `actuators.peak_force_n[1]`), or `None` when the offset is outside every value.
pub fn path_at(source: &str, offset: usize) -> Option<String> {
    fn visit(v: &DeValue<'_>, offset: usize, path: &str, best: &mut Option<(usize, String)>) {
        let mut consider = |p: String, span: Range<usize>, child: &DeValue<'_>| {
            if span.start <= offset && offset < span.end.max(span.start + 1) {
                let len = span.end.saturating_sub(span.start);
                if best.as_ref().is_none_or(|(l, _)| len <= *l) {
                    *best = Some((len, p.clone()));
                }
            }
            visit(child, offset, &p, best);
        };
        match v {
            DeValue::Table(t) => {
                for (k, val) in t.iter() {
                    let p = if path.is_empty() {
                        k.get_ref().to_string()
                    } else {
                        format!("{path}.{}", k.get_ref())
                    };
                    consider(p, val.span(), val.get_ref());
                }
            }
            DeValue::Array(a) => {
                for (i, val) in a.iter().enumerate() {
                    consider(format!("{path}[{i}]"), val.span(), val.get_ref());
                }
            }
            _ => {}
        }
    }
    let doc = DeTable::parse(source).ok()?;
    let root = DeValue::Table(doc.into_inner());
    let mut best = None;
    visit(&root, offset, "", &mut best);
    best.map(|(_, p)| p)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "duration_s = 5\n[controller.arscr]\nxi_min = [1, 2, 3]\n\n[[disturbances]]\nkind = \"step\"\n[[disturbances]]\nkind = \"sine\"\namplitude_n = 4\n";

    #[test]
    fn paths_parse() {
        assert_eq!(
            parse_path("a.b[2].c"),
            vec![
                Seg::Key("a".into()),
                Seg::Key("b".into()),
                Seg::Index(2),
                Seg::Key("c".into())
            ]
        );
    }

    #[test]
    fn finds_values_and_falls_back_to_ancestors() {
        let l = locate(SRC, "controller.arscr.xi_min[2]").unwrap();
        assert!(l.exact);
        assert_eq!(&SRC[l.span], "3");
        let l = locate(SRC, "disturbances[1].amplitude_n").unwrap();
        assert_eq!(&SRC[l.span], "4");
        let l = locate(SRC, "controller.arscr.k1").unwrap();
        assert!(!l.exact);
        assert!(locate(SRC, "plant.m1_kg").is_none());
        let keys: Vec<String> = keys_at(SRC, "disturbances[1]")
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        assert_eq!(keys, ["kind", "amplitude_n"]);
        let off = SRC.find("3]").unwrap();
        assert_eq!(
            path_at(SRC, off).as_deref(),
            Some("controller.arscr.xi_min[2]")
        );
    }
}
