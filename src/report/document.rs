//! Report documents: one list of blocks rendered both as `README.md` and as a
//! self-contained `index.html` (figures referenced beside it). In text, `code` spans
//! become `<code>` in HTML; everything else is escaped.

use std::fmt::Write as _;

/// A piece of a document.
pub enum Block {
    /// A section heading (level 2).
    Heading(String),
    /// A paragraph.
    Paragraph(String),
    /// A bulleted list.
    List(Vec<String>),
    /// A table.
    Table(Table),
    /// An image file beside the document.
    Image {
        /// Relative path.
        path: String,
        /// Alternative text.
        alt: String,
    },
    /// A preformatted block (e.g. a command).
    Code(String),
}

/// A table: an optional row of column groups over its header, and rows of cells. A cell
/// that reads as a number (`12`, `0.41 ± 0.03`, `12 / 1000`, `–`) is right-aligned and
/// never broken; text is left-aligned. A 64-digit fingerprint in a code span shows its
/// first 12 digits (the whole value in the HTML's `title` and in the CSV beside it).
pub struct Table {
    /// Groups over the header: (label, columns spanned), left to right (empty: none).
    pub groups: Vec<(String, usize)>,
    /// Column names.
    pub header: Vec<String>,
    /// Cells, one row per entry.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table without column groups.
    pub fn new(header: Vec<String>, rows: Vec<Vec<String>>) -> Table {
        Table {
            groups: Vec::new(),
            header,
            rows,
        }
    }

    /// With column groups over the header (spans must add up to its width).
    pub fn grouped(mut self, groups: Vec<(String, usize)>) -> Table {
        assert_eq!(
            groups.iter().map(|g| g.1).sum::<usize>(),
            self.header.len(),
            "groups span the header"
        );
        self.groups = groups;
        self
    }

    /// Its header as Markdown reads it (no column groups there: each name is prefixed by
    /// its group's label).
    fn flat_header(&self) -> Vec<String> {
        if self.groups.is_empty() {
            return self.header.clone();
        }
        let mut names = Vec::with_capacity(self.header.len());
        let mut cols = self.header.iter();
        for (label, span) in &self.groups {
            for name in cols.by_ref().take(*span) {
                names.push(if label.is_empty() {
                    name.clone()
                } else {
                    format!("{label}: {name}")
                });
            }
        }
        names
    }
}

/// Whether a cell reads as a number: digits, signs, `.`, `±`, `/`, `%`, `e`, spaces, `–`,
/// parentheses, and at least one digit or a lone `–`.
fn numeric(cell: &str) -> bool {
    let t = cell.trim();
    (t == "–" || t.chars().any(|c| c.is_ascii_digit()))
        && t.chars()
            .all(|c| c.is_ascii_digit() || " .,+-−±/%()e–≈<>".contains(c) || c == '\u{2009}')
}

/// A 64-digit hex fingerprint's short form.
fn short_fingerprint(s: &str) -> Option<&str> {
    (s.len() == 64 && s.bytes().all(|b| b.is_ascii_hexdigit())).then(|| &s[..12])
}

/// `s` with each code span holding a fingerprint shortened (Markdown).
fn inline_markdown(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in s.split('`').enumerate() {
        if i > 0 {
            out.push('`');
        }
        match short_fingerprint(part).filter(|_| i % 2 == 1) {
            Some(short) => out.push_str(short),
            None => out.push_str(part),
        }
    }
    out
}

/// A titled list of blocks.
pub struct Document {
    /// The title (level-1 heading and HTML title).
    pub title: String,
    /// The body.
    pub blocks: Vec<Block>,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Escapes `s` and turns `code` spans into `<code>` elements.
fn inline_html(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in s.split('`').enumerate() {
        if i % 2 == 1 {
            match short_fingerprint(part) {
                Some(short) => {
                    let _ = write!(out, "<code title=\"{part}\">{short}</code>");
                }
                None => {
                    let _ = write!(out, "<code>{}</code>", escape(part));
                }
            }
        } else {
            out.push_str(&escape(part));
        }
    }
    out
}

impl Document {
    /// As Markdown.
    pub fn markdown(&self) -> String {
        let mut md = format!("# {}\n", self.title);
        for b in &self.blocks {
            md.push('\n');
            match b {
                Block::Heading(h) => {
                    let _ = writeln!(md, "## {h}");
                }
                Block::Paragraph(p) => {
                    let _ = writeln!(md, "{}", inline_markdown(p));
                }
                Block::List(items) => {
                    for i in items {
                        let _ = writeln!(md, "- {}", inline_markdown(i));
                    }
                }
                Block::Table(t) => {
                    let header = t.flat_header();
                    let _ = writeln!(md, "| {} |", header.join(" | "));
                    let _ = writeln!(md, "|{}", "---|".repeat(header.len()));
                    for r in &t.rows {
                        let cells: Vec<String> = r.iter().map(|c| inline_markdown(c)).collect();
                        let _ = writeln!(md, "| {} |", cells.join(" | "));
                    }
                }
                Block::Image { path, alt } => {
                    let _ = writeln!(md, "![{alt}]({path})");
                }
                Block::Code(c) => {
                    let _ = writeln!(md, "```\n{c}\n```");
                }
            }
        }
        md
    }

    /// As a standalone HTML page.
    pub fn html(&self) -> String {
        let mut h = format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>\nbody {{ font-family: sans-serif; max-width: 1000px; margin: 2em auto; padding: 0 1em; line-height: 1.45; }}\ntable {{ border-collapse: collapse; margin: 1em 0; max-width: 100%; font-size: 0.85em; }}\nth, td {{ border: 1px solid #ccc; padding: 0.3em 0.4em; text-align: left; vertical-align: top; overflow-wrap: anywhere; }}\nth {{ overflow-wrap: normal; }}\nth.group {{ text-align: center; }}\ntd.num {{ text-align: right; white-space: nowrap; overflow-wrap: normal; }}\nimg {{ max-width: 100%; }}\npre, code {{ background: #f4f4f4; }}\npre {{ padding: 0.6em; overflow-x: auto; }}\n</style>\n</head>\n<body>\n<h1>{t}</h1>\n",
            t = escape(&self.title)
        );
        for b in &self.blocks {
            match b {
                Block::Heading(x) => {
                    let _ = writeln!(h, "<h2>{}</h2>", inline_html(x));
                }
                Block::Paragraph(p) => {
                    let _ = writeln!(h, "<p>{}</p>", inline_html(p));
                }
                Block::List(items) => {
                    h.push_str("<ul>\n");
                    for i in items {
                        let _ = writeln!(h, "<li>{}</li>", inline_html(i));
                    }
                    h.push_str("</ul>\n");
                }
                Block::Table(t) => table_html(&mut h, t),
                Block::Image { path, alt } => {
                    let _ = writeln!(
                        h,
                        "<p><img src=\"{}\" alt=\"{}\"></p>",
                        escape(path),
                        escape(alt)
                    );
                }
                Block::Code(c) => {
                    let _ = writeln!(h, "<pre>{}</pre>", escape(c));
                }
            }
        }
        h.push_str("</body>\n</html>\n");
        h
    }
}

fn table_html(h: &mut String, t: &Table) {
    h.push_str("<table>\n");
    if !t.groups.is_empty() {
        h.push_str("<tr>");
        for (label, span) in &t.groups {
            let _ = write!(
                h,
                "<th colspan=\"{span}\" class=\"group\">{}</th>",
                inline_html(label)
            );
        }
        h.push_str("</tr>\n");
    }
    h.push_str("<tr>");
    for c in &t.header {
        let _ = write!(h, "<th>{}</th>", inline_html(c));
    }
    h.push_str("</tr>\n");
    for r in &t.rows {
        h.push_str("<tr>");
        for c in r {
            if numeric(c) {
                let _ = write!(h, "<td class=\"num\">{}</td>", inline_html(c));
            } else {
                let _ = write!(h, "<td>{}</td>", inline_html(c));
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_renderings_carry_every_block() {
        let d = Document {
            title: "T <1>".into(),
            blocks: vec![
                Block::Heading("Results".into()),
                Block::Paragraph("run `pipe report x`".into()),
                Block::Table(Table::new(
                    vec!["a".into(), "b".into()],
                    vec![vec!["1".into(), "2 & 3".into()]],
                )),
                Block::Image {
                    path: "f.png".into(),
                    alt: "fig".into(),
                },
            ],
        };
        let md = d.markdown();
        assert!(md.starts_with("# T <1>\n"));
        assert!(md.contains("| a | b |\n|---|---|\n| 1 | 2 & 3 |"));
        assert!(md.contains("![fig](f.png)"));
        let html = d.html();
        assert!(html.contains("<title>T &lt;1&gt;</title>"));
        assert!(html.contains("<p>run <code>pipe report x</code></p>"));
        assert!(html.contains("<td class=\"num\">1</td><td>2 &amp; 3</td>"));
        assert!(html.contains("<img src=\"f.png\" alt=\"fig\">"));
    }

    #[test]
    fn numbers_align_right_text_left_and_fingerprints_shorten() {
        for n in ["12", "0.41 ± 0.03", "12 / 1000", "–", "1.2e-5", "(3)"] {
            assert!(numeric(n), "{n}");
        }
        for t in ["baseline", "`x`", "risk data (λ = 0.1)", "", "a1"] {
            assert!(!numeric(t), "{t}");
        }
        let fp = "ab".repeat(32);
        let t = Table::new(
            vec!["NMAC".into(), "paper".into(), "Fingerprint".into()],
            vec![vec!["1".into(), "2".into(), format!("`{fp}`")]],
        )
        .grouped(vec![("NMAC / 1000".into(), 2), (String::new(), 1)]);
        assert_eq!(
            t.flat_header(),
            ["NMAC / 1000: NMAC", "NMAC / 1000: paper", "Fingerprint"]
        );
        let d = Document {
            title: "t".into(),
            blocks: vec![Block::Table(t)],
        };
        let html = d.html();
        assert!(html.contains("<th colspan=\"2\" class=\"group\">NMAC / 1000</th>"));
        assert!(html.contains(&format!("<code title=\"{fp}\">{}</code>", &fp[..12])));
        assert!(d.markdown().contains(&format!("`{}`", &fp[..12])));
        assert!(!d.markdown().contains(&fp));
    }
}
