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
    /// A table: header and rows of cells.
    Table {
        /// Column names.
        header: Vec<String>,
        /// Cells, one row per entry.
        rows: Vec<Vec<String>>,
    },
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
            let _ = write!(out, "<code>{}</code>", escape(part));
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
                    let _ = writeln!(md, "{p}");
                }
                Block::List(items) => {
                    for i in items {
                        let _ = writeln!(md, "- {i}");
                    }
                }
                Block::Table { header, rows } => {
                    let _ = writeln!(md, "| {} |", header.join(" | "));
                    let _ = writeln!(md, "|{}", "---|".repeat(header.len()));
                    for r in rows {
                        let _ = writeln!(md, "| {} |", r.join(" | "));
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
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>\nbody {{ font-family: sans-serif; max-width: 1000px; margin: 2em auto; padding: 0 1em; line-height: 1.45; }}\ntable {{ border-collapse: collapse; margin: 1em 0; }}\nth, td {{ border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }}\nth:first-child, td:first-child {{ text-align: left; }}\nimg {{ max-width: 100%; }}\npre, code {{ background: #f4f4f4; }}\npre {{ padding: 0.6em; overflow-x: auto; }}\n</style>\n</head>\n<body>\n<h1>{t}</h1>\n",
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
                Block::Table { header, rows } => {
                    h.push_str("<table>\n<tr>");
                    for c in header {
                        let _ = write!(h, "<th>{}</th>", inline_html(c));
                    }
                    h.push_str("</tr>\n");
                    for r in rows {
                        h.push_str("<tr>");
                        for c in r {
                            let _ = write!(h, "<td>{}</td>", inline_html(c));
                        }
                        h.push_str("</tr>\n");
                    }
                    h.push_str("</table>\n");
                }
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
                Block::Table {
                    header: vec!["a".into(), "b".into()],
                    rows: vec![vec!["1".into(), "2 & 3".into()]],
                },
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
        assert!(html.contains("<td>2 &amp; 3</td>"));
        assert!(html.contains("<img src=\"f.png\" alt=\"fig\">"));
    }
}
