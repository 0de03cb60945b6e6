//! A scan of XML text that builds nothing: the tags, with comments, CDATA, declarations and
//! quoted attribute values skipped. It bounds the nesting before the recursive parser sees
//! the text, and drops the elements the import does not read (visuals, collisions,
//! materials: meshes and textures that urdf-rs is stricter about than urdfdom).

/// One tag of the text.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Tag<'a> {
    /// `<name …>` or `<name …/>`.
    Start { name: &'a str, self_closing: bool },
    /// `</name>`.
    End { name: &'a str },
    /// A comment, CDATA, declaration or processing instruction.
    Other,
}

/// The tag starting at byte `i` (a `<`) and the byte after it.
fn tag_at(text: &str, i: usize) -> (Tag<'_>, usize) {
    let b = text.as_bytes();
    let find = |from: usize, pat: &[u8]| {
        b[from.min(b.len())..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map_or(b.len(), |p| from + p + pat.len())
    };
    let rest = &b[i..];
    let name_from = |from: usize| {
        let end = b[from..]
            .iter()
            .position(|c| c.is_ascii_whitespace() || *c == b'/' || *c == b'>')
            .map_or(b.len(), |p| from + p);
        // '<' and the delimiters are ASCII: both ends are char boundaries.
        &text[from..end]
    };
    if rest.starts_with(b"<!--") {
        (Tag::Other, find(i + 4, b"-->"))
    } else if rest.starts_with(b"<![CDATA[") {
        (Tag::Other, find(i + 9, b"]]>"))
    } else if rest.starts_with(b"<?") {
        (Tag::Other, find(i + 2, b"?>"))
    } else if rest.starts_with(b"<!") {
        (Tag::Other, find(i + 2, b">"))
    } else if rest.starts_with(b"</") {
        (
            Tag::End {
                name: name_from(i + 2),
            },
            find(i + 2, b">"),
        )
    } else {
        // A start tag ends at the first '>' outside quotes.
        let mut j = i + 1;
        let mut quote = None;
        while j < b.len() {
            match (quote, b[j]) {
                (None, b'"' | b'\'') => quote = Some(b[j]),
                (Some(q), c) if c == q => quote = None,
                (None, b'>') => break,
                _ => {}
            }
            j += 1;
        }
        let self_closing = j < b.len() && b[j - 1] == b'/';
        (
            Tag::Start {
                name: name_from(i + 1),
                self_closing,
            },
            (j + 1).min(b.len()),
        )
    }
}

/// The tags of `text` from byte `from`: (start byte, tag, byte after it).
fn tags(text: &str, from: usize) -> impl Iterator<Item = (usize, Tag<'_>, usize)> + '_ {
    let b = text.as_bytes();
    let mut i = from;
    std::iter::from_fn(move || {
        while i < b.len() && b[i] != b'<' {
            i += 1;
        }
        if i >= b.len() {
            return None;
        }
        let (tag, end) = tag_at(text, i);
        let start = i;
        i = end.max(i + 1);
        Some((start, tag, end))
    })
}

/// How deep the elements of `text` nest, scanning no further than `limit` + 1.
pub(crate) fn depth(text: &str, limit: usize) -> usize {
    let (mut depth, mut deepest) = (0usize, 0usize);
    for (_, tag, _) in tags(text, 0) {
        match tag {
            Tag::Start {
                self_closing: false,
                ..
            } => {
                depth += 1;
                deepest = deepest.max(depth);
                if deepest > limit {
                    return deepest;
                }
            }
            Tag::End { .. } => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

/// `text` without the elements named `names` (with everything inside them). An element
/// left open runs to the end of the text.
pub(crate) fn strip(text: &str, names: &[&str]) -> String {
    let mut out = String::with_capacity(text.len());
    let mut copied = 0;
    let mut skip_to = 0;
    for (start, tag, end) in tags(text, 0) {
        if start < skip_to {
            continue;
        }
        let Tag::Start { name, self_closing } = tag else {
            continue;
        };
        if !names.contains(&name) {
            continue;
        }
        let stop = if self_closing {
            end
        } else {
            let mut open = 1usize;
            let mut stop = text.len();
            for (_, inner, inner_end) in tags(text, end) {
                match inner {
                    Tag::Start {
                        name: n,
                        self_closing: false,
                    } if n == name => open += 1,
                    Tag::End { name: n } if n == name => {
                        open -= 1;
                        if open == 0 {
                            stop = inner_end;
                            break;
                        }
                    }
                    _ => {}
                }
            }
            stop
        };
        out.push_str(&text[copied..start]);
        copied = stop;
        skip_to = stop;
    }
    out.push_str(&text[copied.min(text.len())..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_skips_comments_quotes_and_self_closing_tags() {
        assert_eq!(depth("<a><b/><c x='>'><!-- <d><e> --></c></a>", 64), 2);
        assert_eq!(depth(&"<a>".repeat(1000), 10), 11);
    }

    #[test]
    fn strip_drops_whole_elements_and_keeps_the_rest() {
        let text = r#"<robot><link name="a"><visual><geometry><mesh filename="x"/></geometry><visual/></visual><inertial/></link><material name="m"><texture/></material><collision/></robot>"#;
        assert_eq!(
            strip(text, &["visual", "collision", "material"]),
            r#"<robot><link name="a"><inertial/></link></robot>"#
        );
        assert_eq!(strip("<a><visual>", &["visual"]), "<a>");
        assert_eq!(strip("<visualise/>", &["visual"]), "<visualise/>");
    }
}
