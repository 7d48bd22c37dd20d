//! Report pages looked at in a real browser: headless Chromium (`PIPE_CHROMIUM`, installed by
//! `scripts/chromium/up.sh`; `scripts/test` sets `PIPE_TEST_BROWSER=1`, which makes its
//! absence an error) lays a page out at a given window width, and a script in a copy of the
//! page reports each table's width against the text column's.

use std::path::Path;
use std::process::Command;

/// Each table's rendered width and the text column's, in CSS pixels, at `window` px wide;
/// `None` (said on stderr) where no browser is configured.
pub(crate) fn table_widths(page: &Path, window: u32) -> Option<(f64, Vec<f64>)> {
    let Ok(chromium) = std::env::var("PIPE_CHROMIUM") else {
        assert!(
            std::env::var_os("PIPE_TEST_BROWSER").is_none(),
            "PIPE_TEST_BROWSER is set but PIPE_CHROMIUM is not: `eval \"$(bash scripts/chromium/up.sh)\"`"
        );
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: no browser (PIPE_CHROMIUM is unset)"
        );
        return None;
    };
    let html = std::fs::read_to_string(page).unwrap();
    let probe = "<script>\nconst col = document.body.clientWidth - parseFloat(getComputedStyle(document.body).paddingLeft) - parseFloat(getComputedStyle(document.body).paddingRight);\nconst ws = [...document.querySelectorAll('table')].map(t => t.getBoundingClientRect().width);\ndocument.body.setAttribute('data-widths', JSON.stringify({ column: col, tables: ws }));\n</script>\n</body>";
    let probed = page.with_file_name("probe-widths.html");
    std::fs::write(&probed, html.replace("</body>", probe)).unwrap();
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--window-size={window},1000"))
        .arg("--dump-dom")
        .arg(format!("file://{}", probed.display()))
        .output()
        .expect("chromium runs");
    std::fs::remove_file(&probed).unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let start = dom.find("data-widths=\"").unwrap_or_else(|| {
        panic!(
            "no widths in the page: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    }) + 13;
    let json = dom[start..]
        .split('"')
        .next()
        .unwrap()
        .replace("&quot;", "\"");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let tables = v["tables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_f64().unwrap())
        .collect();
    Some((v["column"].as_f64().unwrap(), tables))
}

/// Asserts that no table of `page` is wider than its text column at 1,280 px.
pub(crate) fn assert_tables_fit(page: &Path) {
    if let Some((column, tables)) = table_widths(page, 1280) {
        assert!(!tables.is_empty(), "{} has no tables", page.display());
        for (i, w) in tables.iter().enumerate() {
            assert!(
                *w <= column + 0.5,
                "{}: table {} is {w:.0} px wide, the text column {column:.0} px",
                page.display(),
                i + 1
            );
        }
    }
}
