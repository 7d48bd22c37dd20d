//! Sweeps: a 3×4 matrix gives 12 instances; a new axis value runs only the new instances
//! (and the gathering stage, whose set of inputs changed).

use crate::support::TestProject;

fn sweep(a: &str) -> String {
    format!(
        r#"version: 1
stages:
  cell:
    kind: command
    matrix:
      vars.a: [{a}]
      vars.b: [w, x, y, z]
    params:
      argv: [sh, -c, 'echo {{vars.a}}{{vars.b}} > {{out}}/cell.txt']
  row:
    kind: command
    inputs: {{ cells: {{ gather: cell, over: [vars.b] }} }}
    params:
      argv: [sh, -c, 'for d in "$@"; do cat "$d/cell.txt"; done > {{out}}/row.txt', row, '{{inputs.cells}}']
  all:
    kind: command
    publish: true
    inputs: {{ cells: {{ gather: cell }} }}
    params:
      argv: [sh, -c, 'echo $# > {{out}}/n.txt', all, '{{inputs.cells}}']
"#
    )
}

#[test]
fn three_by_four_expands_to_twelve_and_grows_by_the_new_row() {
    let p = TestProject::new();
    p.pipeline("sweep", &sweep("1, 2, 3"));
    let r = p.run("sweep", &[]).success();
    let cells: Vec<String> = r
        .ran()
        .into_iter()
        .filter(|n| n.starts_with("cell["))
        .collect();
    assert_eq!(cells.len(), 12);
    assert!(
        cells.contains(&"cell[vars.a=2,vars.b=x]".to_string()),
        "{cells:?}"
    );
    // `row` fans out over `vars.a` and gathers over `vars.b`.
    let rows: Vec<String> = r
        .ran()
        .into_iter()
        .filter(|n| n.starts_with("row"))
        .collect();
    assert_eq!(rows, ["row[vars.a=1]", "row[vars.a=2]", "row[vars.a=3]"]);
    assert!(r.ran().contains(&"all".to_string()));

    p.pipeline("sweep", &sweep("1, 2, 3, 4"));
    let r = p.run("sweep", &[]).success();
    let mut want = vec![
        "all".to_string(),
        "cell[vars.a=4,vars.b=w]".into(),
        "cell[vars.a=4,vars.b=x]".into(),
        "cell[vars.a=4,vars.b=y]".into(),
        "cell[vars.a=4,vars.b=z]".into(),
        "row[vars.a=4]".into(),
    ];
    want.sort();
    assert_eq!(r.ran(), want);
    let all = std::fs::read_to_string(p.path().join("reports/sweep/all/n.txt")).unwrap();
    assert_eq!(all, "16\n");
}

#[test]
fn gather_reruns_only_when_its_set_changes() {
    let p = TestProject::new();
    p.pipeline("sweep", &sweep("1, 2"));
    p.run("sweep", &[]).success();
    // Same set, written in another order: nothing reruns.
    p.pipeline("sweep", &sweep("2, 1"));
    assert!(p.run("sweep", &[]).success().ran().is_empty());
    // A smaller set: only the gathering stage reruns.
    p.pipeline("sweep", &sweep("1"));
    assert_eq!(p.run("sweep", &[]).success().ran(), ["all"]);
}

#[test]
fn zip_include_exclude_shape_the_instances() {
    let p = TestProject::new();
    p.pipeline(
        "z",
        r#"version: 1
stages:
  t:
    kind: command
    matrix:
      vars.a: [1, 2]
      zip: { vars.s: [10, 20], vars.d: [11, 21] }
      exclude: [{ vars.a: 1, vars.s: 20 }]
      include: [{ vars.a: 9, vars.s: 0, vars.d: 0 }]
    params:
      argv: [sh, -c, 'echo {vars.a} {vars.s} {vars.d} > {out}/t.txt']
"#,
    );
    let r = p.run("z", &[]).success();
    assert_eq!(
        r.ran(),
        [
            "t[vars.a=1,vars.d=11,vars.s=10]",
            "t[vars.a=2,vars.d=11,vars.s=10]",
            "t[vars.a=2,vars.d=21,vars.s=20]",
            "t[vars.a=9,vars.d=0,vars.s=0]",
        ]
    );
}
