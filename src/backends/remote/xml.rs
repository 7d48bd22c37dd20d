//! Reading the few fields pipe needs from the XML that S3 and WebDAV servers answer with —
//! element text by local name, whatever namespace prefix the server uses. Not a parser:
//! answers are short, flat and machine-written; a field that is not found is `None`.

/// The inner text of every element named `local` (`<local>`, `<D:local>`, …), in order.
pub(crate) fn elements<'a>(xml: &'a str, local: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(open) = find_open(rest, local) {
        let (tag, after) = (open.0, &rest[open.1..]);
        let close = format!("</{tag}>");
        let Some(end) = after.find(&close) else { break };
        out.push(&after[..end]);
        rest = &after[end + close.len()..];
    }
    out
}

/// The inner text of the first element named `local`.
pub(crate) fn field<'a>(xml: &'a str, local: &str) -> Option<&'a str> {
    elements(xml, local).into_iter().next()
}

/// The first opening tag `<local>` or `<prefix:local>` (no attributes needed, but allowed):
/// its qualified name and the offset just past it.
fn find_open<'a>(xml: &'a str, local: &str) -> Option<(&'a str, usize)> {
    let mut from = 0;
    while let Some(lt) = xml[from..].find('<') {
        let start = from + lt + 1;
        let gt = start + xml[start..].find('>')?;
        let inner = &xml[start..gt];
        let name = inner.split_whitespace().next().unwrap_or_default();
        let bare = name.rsplit(':').next().unwrap_or_default();
        if bare == local && !name.starts_with('/') && !inner.ends_with('/') {
            return Some((name, gt + 1));
        }
        from = gt + 1;
    }
    None
}

/// `s` with the five predefined entities decoded.
pub(crate) fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// `s` escaped for element text.
pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_elements_whatever_their_prefix() {
        let xml = "<?xml version=\"1.0\"?><D:multistatus xmlns:D=\"DAV:\"><D:response><D:href>/a/cas/1</D:href></D:response><D:response><D:href>/a/cas/2</D:href><D:collection/></D:response></D:multistatus>";
        assert_eq!(elements(xml, "href"), vec!["/a/cas/1", "/a/cas/2"]);
        assert_eq!(elements(xml, "response").len(), 2);
        assert_eq!(
            field("<Error><Code>NoSuchKey</Code></Error>", "Code"),
            Some("NoSuchKey")
        );
        assert_eq!(field("<Error></Error>", "Code"), None);
        assert_eq!(unescape(&escape("\"e&t<\"")), "\"e&t<\"");
    }
}
