//! Unit tests of `matrix.rs`.
use super::*;
use crate::engine::pipeline::yaml::parse;

fn rows(text: &str) -> Vec<Row> {
    let node = parse(text).unwrap();
    let mut problems = Vec::new();
    let m = parse_matrix(&node, &["a", "b", "c"], "k", &mut problems);
    assert!(problems.is_empty(), "{problems:?}");
    m.unwrap().rows()
}

#[test]
fn product_is_cartesian_and_ordered() {
    let r = rows("{a: [1, 2, 3], b: [x, y, z, w]}");
    assert_eq!(r.len(), 12);
    assert_eq!(r[0]["a"], 1);
    assert_eq!(r[1]["b"], "y");
}

#[test]
fn zip_include_exclude() {
    let r = rows(
        "{a: [1, 2], zip: {b: [1, 2], c: [3, 4]}, exclude: [{a: 1, b: 2}], include: [{a: 9, b: 9, c: 9}]}",
    );
    assert_eq!(r.len(), 4);
    assert!(r.iter().all(|row| row.len() == 3));
    assert!(!r.iter().any(|row| row["a"] == 1 && row["b"] == 2));
    assert_eq!(r[3]["a"], 9);
}

#[test]
fn a_zipped_axis_may_repeat_a_value_but_not_a_tuple() {
    let r = rows("{zip: {a: [1, 2], b: [0.1, 0.1]}}");
    assert_eq!(r.len(), 2);
    assert_eq!((&r[0]["a"], &r[1]["a"]), (&1.into(), &2.into()));
    assert!(r.iter().all(|row| row["b"] == 0.1));
    let node = parse("{zip: {a: [1, 1], b: [0.1, 0.1]}}").unwrap();
    let mut problems = Vec::new();
    assert!(parse_matrix(&node, &["a", "b"], "k", &mut problems).is_none());
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].message.contains("(a=1, b=0.1) twice"),
        "{problems:?}"
    );
    // Outside `zip` a repeat is still an error.
    let node = parse("{a: [1, 1]}").unwrap();
    let mut problems = Vec::new();
    assert!(parse_matrix(&node, &["a"], "k", &mut problems).is_none());
    assert!(problems[0].message.contains("lists `1` twice"));
}

#[test]
fn axes_that_bind_nothing_are_reported() {
    let node = parse("{alfa: [1]}").unwrap();
    let mut problems = Vec::new();
    assert!(parse_matrix(&node, &["alpha"], "k", &mut problems).is_none());
    assert_eq!(problems.len(), 1);
    assert!(problems[0].message.contains("binds no param"));
}

#[test]
fn ranges_give_integers_and_bad_ranges_are_reported() {
    let r = rows("{a: {range: 3}, b: {range: [10, 12]}}");
    assert_eq!(r.len(), 6);
    assert_eq!(r[0]["a"], 0);
    assert_eq!(r[5]["a"], 2);
    assert_eq!(r[1]["b"], 11);
    for bad in [
        "{a: {range: 0}}",
        "{a: {range: [5, 2]}}",
        "{a: {range: 1.5}}",
        "{a: {range: [1]}}",
        "{a: {range: 1000000}}",
    ] {
        let node = parse(bad).unwrap();
        let mut problems = Vec::new();
        assert!(
            parse_matrix(&node, &["a"], "k", &mut problems).is_none(),
            "{bad}"
        );
        assert!(
            problems[0].message.contains("`range`"),
            "{bad}: {problems:?}"
        );
    }
}
