//! A small, strict-enough scanner for the flat XML documents the Net F/T serves.
//!
//! It checks that elements nest and close properly (with a depth limit), skips the prolog,
//! comments, `<!DOCTYPE>` and attributes, and collects the *leaf* elements (elements without
//! child elements) with their trimmed text. Entities are left undecoded: every value this crate
//! reads is a number, a `;`-separated list of numbers or a unit string. Not on the hot path,
//! so it may allocate.

use crate::error::{Error, Result};

/// Deepest element nesting accepted (the documents are `<root><leaf>..</leaf></root>`).
pub const MAX_DEPTH: usize = 16;
/// Largest document accepted, in bytes (real ones are a few kB).
pub const MAX_DOCUMENT_LEN: usize = 1 << 20;

/// A leaf element: its name and trimmed text content.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Leaf<'a> {
    /// Element name.
    pub name: &'a str,
    /// Trimmed text between the start and end tag (empty for `<name/>`).
    pub text: &'a str,
}

/// The scanned document: the root element's name and its leaves in document order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Document<'a> {
    /// Name of the root element.
    pub root: &'a str,
    /// All leaf elements (at any depth below the root).
    pub leaves: Vec<Leaf<'a>>,
}

fn malformed(offset: usize, reason: &'static str) -> Error {
    Error::MalformedXml { offset, reason }
}

fn find_from(doc: &str, from: usize, pattern: &str) -> Option<usize> {
    doc.get(from..)?.find(pattern).map(|at| from + at)
}

fn is_name_char(ch: char) -> bool {
    ch.is_alphanumeric() || matches!(ch, '_' | '-' | '.' | ':')
}

/// Scans `doc`.
///
/// # Errors
/// [`Error::MalformedXml`] with the byte offset of the problem.
pub fn scan(doc: &str) -> Result<Document<'_>> {
    if doc.len() > MAX_DOCUMENT_LEN {
        return Err(malformed(MAX_DOCUMENT_LEN, "document too large"));
    }
    let mut stack: [&str; MAX_DEPTH] = [""; MAX_DEPTH];
    let mut depth = 0usize;
    let mut root: Option<&str> = None;
    let mut leaves = Vec::new();
    // Start of the text after the most recent start tag, if no child element followed it yet.
    let mut open_leaf_text: Option<usize> = None;
    let mut pos = 0usize;

    while let Some(lt) = find_from(doc, pos, "<") {
        let text_before = &doc[pos..lt];
        if depth == 0 && !text_before.trim().is_empty() {
            return Err(malformed(pos, "text outside the root element"));
        }
        let rest = &doc[lt..];
        if rest.starts_with("<?") {
            let end = find_from(doc, lt, "?>").ok_or(malformed(lt, "unterminated <?"))?;
            pos = end + 2;
            continue;
        }
        if rest.starts_with("<!--") {
            let end = find_from(doc, lt + 4, "-->").ok_or(malformed(lt, "unterminated comment"))?;
            pos = end + 3;
            continue;
        }
        if rest.starts_with("<![CDATA[") {
            return Err(malformed(lt, "CDATA sections are not supported"));
        }
        if rest.starts_with("<!") {
            if depth > 0 {
                return Err(malformed(lt, "declaration inside an element"));
            }
            let end = find_from(doc, lt, ">").ok_or(malformed(lt, "unterminated <!"))?;
            pos = end + 1;
            continue;
        }
        let gt = tag_end(doc, lt)?;
        let inner = &doc[lt + 1..gt];
        if let Some(closing) = inner.strip_prefix('/') {
            let name = closing.trim_end();
            if depth == 0 {
                return Err(malformed(lt, "closing tag without an open element"));
            }
            if stack[depth - 1] != name {
                return Err(malformed(lt, "closing tag does not match the open element"));
            }
            if let Some(start) = open_leaf_text.take() {
                leaves.push(Leaf {
                    name,
                    text: doc[start..lt].trim(),
                });
            }
            depth -= 1;
        } else {
            let self_closing = inner.ends_with('/');
            let body = if self_closing {
                &inner[..inner.len() - 1]
            } else {
                inner
            };
            let name_len = body
                .find(|ch: char| !is_name_char(ch))
                .unwrap_or(body.len());
            let name = &body[..name_len];
            let after = &body[name_len..];
            if name.is_empty() || !after.is_empty() && !after.starts_with(char::is_whitespace) {
                return Err(malformed(lt, "bad element name"));
            }
            if depth == 0 && root.is_some() {
                return Err(malformed(lt, "more than one root element"));
            }
            if depth == 0 {
                root = Some(name);
            }
            if self_closing {
                if depth > 0 {
                    leaves.push(Leaf { name, text: "" });
                }
                open_leaf_text = None;
            } else {
                if depth == MAX_DEPTH {
                    return Err(malformed(lt, "elements nested too deeply"));
                }
                stack[depth] = name;
                depth += 1;
                // The root is never a leaf of interest; only elements below it are.
                open_leaf_text = (depth > 1).then_some(gt + 1);
            }
        }
        pos = gt + 1;
    }
    if depth != 0 {
        return Err(malformed(doc.len(), "unclosed element at end of document"));
    }
    if !doc[pos..].trim().is_empty() {
        return Err(malformed(pos, "text outside the root element"));
    }
    let root = root.ok_or(malformed(0, "no root element"))?;
    Ok(Document { root, leaves })
}

/// Finds the `>` that ends the tag starting at `lt`, skipping quoted attribute values.
fn tag_end(doc: &str, lt: usize) -> Result<usize> {
    let mut quote: Option<char> = None;
    for (offset, ch) in doc[lt + 1..].char_indices() {
        match (quote, ch) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(ch),
            (None, '>') => return Ok(lt + 1 + offset),
            (None, '<') => return Err(malformed(lt, "'<' inside a tag")),
            (None, _) => {}
        }
    }
    Err(malformed(lt, "unterminated tag"))
}

impl<'a> Document<'a> {
    /// The text of the leaf `tag`, if it appears exactly once.
    ///
    /// # Errors
    /// [`Error::DuplicateTag`] if it appears more than once.
    pub fn unique(&self, tag: &'static str) -> Result<Option<&'a str>> {
        let mut found = None;
        for leaf in self.leaves.iter().filter(|leaf| leaf.name == tag) {
            if found.is_some() {
                return Err(Error::DuplicateTag { tag });
            }
            found = Some(leaf.text);
        }
        Ok(found)
    }

    /// The text of the leaf `tag`, which must appear exactly once.
    ///
    /// # Errors
    /// [`Error::MissingTag`] or [`Error::DuplicateTag`].
    pub fn required(&self, tag: &'static str) -> Result<&'a str> {
        self.unique(tag)?.ok_or(Error::MissingTag { tag })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scans_a_flat_document_with_prolog_comments_and_attributes() {
        let doc = "<?xml version=\"1.0\"?>\n<!-- dump -->\n<netft a='1>2'>\n\
                   <cfgcpf> 1000000 </cfgcpf><empty/><x k=\"v\">t</x>\n</netft>\n";
        let scanned = scan(doc).expect("well formed");
        assert_eq!(scanned.root, "netft");
        assert_eq!(
            scanned.leaves,
            vec![
                Leaf {
                    name: "cfgcpf",
                    text: "1000000"
                },
                Leaf {
                    name: "empty",
                    text: ""
                },
                Leaf {
                    name: "x",
                    text: "t"
                },
            ]
        );
        assert_eq!(scanned.required("cfgcpf"), Ok("1000000"));
        assert_eq!(
            scanned.required("cfgcpt"),
            Err(Error::MissingTag { tag: "cfgcpt" })
        );
    }

    #[test]
    fn duplicates_are_reported_by_tag() {
        let scanned = scan("<netft><a>1</a><a>2</a></netft>").expect("well formed");
        assert_eq!(scanned.unique("a"), Err(Error::DuplicateTag { tag: "a" }));
    }

    #[test]
    fn malformed_documents_are_typed_errors() {
        let cases: &[(&str, &str)] = &[
            ("", "no root element"),
            (
                "<netft><a>1</b></netft>",
                "closing tag does not match the open element",
            ),
            ("<netft><a>1</a>", "unclosed element at end of document"),
            ("<netft><a", "unterminated tag"),
            ("<netft></netft><x/>", "more than one root element"),
            ("junk<netft/>", "text outside the root element"),
            ("<netft/>junk", "text outside the root element"),
            ("</netft>", "closing tag without an open element"),
            ("<netft><!-- x", "unterminated comment"),
            ("<netft><a <b>1</a></netft>", "'<' inside a tag"),
            ("<netft><></netft>", "bad element name"),
            (
                "<netft><![CDATA[x]]></netft>",
                "CDATA sections are not supported",
            ),
        ];
        for (doc, reason) in cases {
            match scan(doc) {
                Err(Error::MalformedXml { reason: got, .. }) => assert_eq!(got, *reason, "{doc}"),
                other => panic!("{doc}: expected MalformedXml({reason}), got {other:?}"),
            }
        }
        let deep = "<a>".repeat(MAX_DEPTH + 1);
        assert!(matches!(
            scan(&deep),
            Err(Error::MalformedXml {
                reason: "elements nested too deeply",
                ..
            })
        ));
    }
}
