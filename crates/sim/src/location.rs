//! Maps between places in a TOML file: byte spans, `line:column`, and dotted key paths.

use std::ops::Range;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// 1-based line and column of byte `offset` in `source`.
pub fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(source.len());
    let before = &source[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(offset, |i| offset - i - 1) + 1;
    (line, column)
}

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    /// `a.key`.
    Key(String),
    /// `a[3]`.
    Index(usize),
}

/// Parses `controller.pfl.x.k1` or `obstacles[2].radius` into segments.
pub fn parse_path(path: &str) -> Vec<Segment> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let mut rest = part;
        if let Some(open) = rest.find('[') {
            if open > 0 {
                out.push(Segment::Key(rest[..open].to_string()));
            }
            rest = &rest[open..];
            while let Some(stripped) = rest.strip_prefix('[') {
                let close = stripped.find(']').unwrap_or(stripped.len());
                if let Ok(i) = stripped[..close].parse() {
                    out.push(Segment::Index(i));
                }
                rest = stripped.get(close + 1..).unwrap_or("");
            }
        } else if !rest.is_empty() {
            out.push(Segment::Key(rest.to_string()));
        }
    }
    out
}

/// Span of the value at `path`, or of its deepest existing ancestor (a missing key is
/// reported where its table is).
pub fn span_of(source: &str, path: &str) -> Option<Range<usize>> {
    let document = DeTable::parse(source).ok()?;
    let mut span = document.span();
    let root = DeValue::Table(document.into_inner());
    let mut current: &DeValue<'_> = &root;
    for segment in parse_path(path) {
        let next: Option<&Spanned<DeValue<'_>>> = match (&segment, current) {
            (Segment::Key(k), DeValue::Table(t)) => {
                t.iter().find(|(key, _)| key.get_ref().as_ref() == k.as_str()).map(|(_, v)| v)
            }
            (Segment::Index(i), DeValue::Array(a)) => a.get(*i),
            _ => None,
        };
        match next {
            Some(value) => {
                span = value.span();
                current = value.get_ref();
            }
            None => break,
        }
    }
    Some(span)
}

/// The dotted path of the innermost key whose key or value holds byte range `target`.
pub fn path_at(source: &str, target: &Range<usize>) -> Option<String> {
    let document = DeTable::parse(source).ok()?;
    find(&DeValue::Table(document.into_inner()), target)
}

fn holds(span: &Range<usize>, target: &Range<usize>) -> bool {
    span.start <= target.start && target.start < span.end.max(span.start + 1)
}

/// Tables and arrays of tables carry only their header's span, so the search descends into
/// every child rather than pruning by the parent's span.
fn find(value: &DeValue<'_>, target: &Range<usize>) -> Option<String> {
    match value {
        DeValue::Table(t) => t.iter().find_map(|(key, child)| {
            let name = key.get_ref().to_string();
            let here = holds(&key.span(), target) || holds(&child.span(), target);
            match find(child.get_ref(), target) {
                Some(sub) if sub.starts_with('[') => Some(format!("{name}{sub}")),
                Some(sub) => Some(format!("{name}.{sub}")),
                None => here.then_some(name),
            }
        }),
        DeValue::Array(a) => a.iter().enumerate().find_map(|(i, child)| {
            let here = holds(&child.span(), target);
            match find(child.get_ref(), target) {
                Some(sub) if sub.starts_with('[') => Some(format!("[{i}]{sub}")),
                Some(sub) => Some(format!("[{i}].{sub}")),
                None => here.then(|| format!("[{i}]")),
            }
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "name = \"x\"\n[load]\nmass = 0.05\n\n[[obstacles]]\nradius = 1\n\n[[obstacles]]\nradius = -2\n";

    #[test]
    fn finds_nested_keys_and_array_entries() {
        let span = span_of(DOC, "obstacles[1].radius").unwrap();
        assert_eq!(&DOC[span.clone()], "-2");
        assert_eq!(line_column(DOC, span.start), (9, 10));
        assert_eq!(path_at(DOC, &span).as_deref(), Some("obstacles[1].radius"));
        let span = span_of(DOC, "load.mass").unwrap();
        assert_eq!(&DOC[span], "0.05");
    }

    #[test]
    fn missing_key_points_at_its_table() {
        // Tables carry their header's span: a missing key is reported at its table's header.
        let span = span_of(DOC, "load.cable_length").unwrap();
        assert_eq!(&DOC[span.clone()], "[load]");
        assert_eq!(line_column(DOC, span.start).0, 2);
    }

    #[test]
    fn parses_paths() {
        assert_eq!(
            parse_path("a.b[2].c"),
            vec![Segment::Key("a".into()), Segment::Key("b".into()), Segment::Index(2), Segment::Key("c".into())]
        );
    }
}
