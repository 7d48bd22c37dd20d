//! What a pipeline tells a cluster scheduler and nothing else: a `slurm:` block at the top of
//! the file or in a stage (partition, account, qos, constraint, extra `sbatch` options), and
//! the `memory` and `time` of `resources:`. None of it joins a key: where an instance runs
//! must not change what it computes.

use serde::{Deserialize, Serialize};

use crate::engine::pipeline::fields::{fields, mapping};
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::yaml::{Node, Value};

const SLURM_FIELDS: &[&str] = &["partition", "account", "qos", "constraint", "options"];

/// `sbatch` options from a `slurm:` block. A stage's block overrides the file's field by
/// field; `options` add to the file's.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SlurmBlock {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--qos`.
    pub qos: Option<String>,
    /// `--constraint`.
    pub constraint: Option<String>,
    /// More `sbatch` options, each one argument (`--exclusive`, `--nice=10`).
    pub options: Vec<String>,
}

impl SlurmBlock {
    /// `self` (a stage's block) over `base` (the file's).
    pub(crate) fn over(self, base: &SlurmBlock) -> SlurmBlock {
        let pick = |own: Option<String>, base: &Option<String>| own.or_else(|| base.clone());
        SlurmBlock {
            partition: pick(self.partition, &base.partition),
            account: pick(self.account, &base.account),
            qos: pick(self.qos, &base.qos),
            constraint: pick(self.constraint, &base.constraint),
            options: base.options.iter().cloned().chain(self.options).collect(),
        }
    }

    /// The `sbatch` arguments, in a fixed order.
    pub fn sbatch_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        for (flag, value) in [
            ("--partition", &self.partition),
            ("--account", &self.account),
            ("--qos", &self.qos),
            ("--constraint", &self.constraint),
        ] {
            if let Some(v) = value {
                args.push(format!("{flag}={v}"));
            }
        }
        args.extend(self.options.iter().cloned());
        args
    }
}

/// A plain value: no whitespace or control characters, not empty, not an option itself.
fn plain(text: &str) -> bool {
    !text.is_empty()
        && !text.starts_with('-')
        && text.chars().all(|c| !c.is_whitespace() && !c.is_control())
}

/// Reads a `slurm:` block (`what` names where it is, for messages).
pub(super) fn read_slurm_block(
    node: &Node,
    what: &str,
    problems: &mut Vec<Problem>,
) -> Option<SlurmBlock> {
    let entries = mapping(
        node,
        what,
        "write `slurm: { partition: gpu, account: lab, options: [\"--exclusive\"] }`",
        problems,
    )?;
    let mut out = SlurmBlock::default();
    for (k, v) in fields(entries, SLURM_FIELDS, what, problems).iter() {
        let field = k.name.as_str();
        if field == "options" {
            let Value::Seq(items) = &v.value else {
                problems.push(
                    Problem::new(
                        v.loc,
                        format!("`options` must be a list, found {}", v.describe()),
                    )
                    .hint("write `options: [\"--exclusive\", \"--nice=10\"]`"),
                );
                continue;
            };
            for item in items {
                match item.as_str() {
                    Some(o)
                        if o.starts_with("--")
                            && o.len() > 2
                            && o.chars().all(|c| !c.is_control())
                            && !o.contains(char::is_whitespace) =>
                    {
                        out.options.push(o.to_string());
                    }
                    _ => problems.push(
                        Problem::new(
                            item.loc,
                            format!(
                                "an `sbatch` option must be one `--name[=value]` argument without spaces, found {}",
                                item.describe()
                            ),
                        )
                        .hint("write `--nice=10`, not `--nice 10`"),
                    ),
                }
            }
            continue;
        }
        let value = match &v.value {
            Value::Str(s) if plain(s) => s.clone(),
            Value::Int(n) => n.to_string(),
            _ => {
                problems.push(Problem::new(
                    v.loc,
                    format!(
                        "`{field}` must be one word (no spaces, not starting with `-`), found {}",
                        v.describe()
                    ),
                ));
                continue;
            }
        };
        let slot = match field {
            "partition" => &mut out.partition,
            "account" => &mut out.account,
            "qos" => &mut out.qos,
            "constraint" => &mut out.constraint,
            _ => unreachable!("`fields` keeps only the slurm fields"),
        };
        *slot = Some(value);
    }
    Some(out)
}

/// `memory:` in MiB: a whole number of MiB, or `512M`, `4G`, `1T` (binary units, an
/// optional `B`/`iB`).
pub(super) fn parse_memory(node: &Node) -> Result<u64, String> {
    let bad = || {
        format!(
            "`memory` must be a positive size such as `512M`, `4G` or a number of MiB, found {}",
            node.describe()
        )
    };
    match &node.value {
        Value::Int(n) if *n > 0 => Ok(u64::try_from(*n).map_err(|_| bad())?),
        Value::Str(s) => {
            let t = s.trim();
            let t = t
                .strip_suffix("iB")
                .or_else(|| t.strip_suffix('B'))
                .unwrap_or(t);
            let (digits, unit) =
                t.split_at(t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len()));
            let n: u64 = digits.parse().map_err(|_| bad())?;
            let scale = match unit {
                "" | "M" | "m" => 1,
                "G" | "g" => 1024,
                "T" | "t" => 1024 * 1024,
                _ => return Err(bad()),
            };
            n.checked_mul(scale).filter(|&m| m > 0).ok_or_else(bad)
        }
        _ => Err(bad()),
    }
}

/// A duration in seconds: `90s`, `30m`, `2h`, `1d`, or `[D-]HH:MM:SS` (Slurm's forms).
pub(crate) fn duration_secs(text: &str) -> Option<u64> {
    let t = text.trim();
    if let Some((n, scale)) = [('s', 1), ('m', 60), ('h', 3600), ('d', 86_400)]
        .iter()
        .find_map(|&(u, k)| t.strip_suffix(u).map(|n| (n, k)))
    {
        return n.parse::<u64>().ok().and_then(|n| n.checked_mul(scale));
    }
    let (days, clock) = match t.split_once('-') {
        Some((d, c)) => (d.parse::<u64>().ok()?, c),
        None => (0, t),
    };
    let parts: Vec<Option<u64>> = clock.split(':').map(|p| p.parse().ok()).collect();
    match parts.as_slice() {
        [Some(h), Some(m), Some(s)] if *m < 60 && *s < 60 => {
            Some(days * 86_400 + h * 3600 + m * 60 + s)
        }
        _ => None,
    }
}

/// `time:` in seconds: a number of minutes (as Slurm reads it), `90s`, `30m`, `2h`, `1d`, or
/// `[D-]HH:MM:SS`.
pub(super) fn parse_time(node: &Node) -> Result<u64, String> {
    let bad = || {
        format!(
            "`time` must be a positive duration such as `30m`, `2h`, `1-12:00:00` or a number of minutes, found {}",
            node.describe()
        )
    };
    let secs = match &node.value {
        Value::Int(n) if *n > 0 => u64::try_from(*n).map_err(|_| bad())?.checked_mul(60),
        Value::Str(s) => duration_secs(s),
        _ => None,
    };
    secs.filter(|&s| s > 0).ok_or_else(bad)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(text: &str) -> Node {
        crate::engine::pipeline::yaml::parse(text).unwrap()
    }

    #[test]
    fn memory_and_time_read_as_slurm_does() {
        assert_eq!(parse_memory(&node("512")), Ok(512));
        assert_eq!(parse_memory(&node("4G")), Ok(4096));
        assert_eq!(parse_memory(&node("2GiB")), Ok(2048));
        assert_eq!(parse_memory(&node("1T")), Ok(1 << 20));
        assert!(parse_memory(&node("0")).is_err());
        assert!(parse_memory(&node("4X")).is_err());
        assert!(parse_memory(&node("-1")).is_err());
        assert_eq!(parse_time(&node("30")), Ok(1800));
        assert_eq!(parse_time(&node("90s")), Ok(90));
        assert_eq!(parse_time(&node("2h")), Ok(7200));
        assert_eq!(parse_time(&node("1-12:00:00")), Ok(129_600));
        assert_eq!(parse_time(&node("01:30:00")), Ok(5400));
        assert!(parse_time(&node("1:75:00")).is_err());
        assert!(parse_time(&node("soon")).is_err());
    }

    #[test]
    fn a_stage_block_overrides_the_file_and_adds_options() {
        let file = SlurmBlock {
            partition: Some("cpu".into()),
            account: Some("lab".into()),
            options: vec!["--nice=10".into()],
            ..SlurmBlock::default()
        };
        let stage = SlurmBlock {
            partition: Some("gpu".into()),
            options: vec!["--exclusive".into()],
            ..SlurmBlock::default()
        };
        assert_eq!(
            stage.over(&file).sbatch_args(),
            [
                "--partition=gpu",
                "--account=lab",
                "--nice=10",
                "--exclusive"
            ]
        );
    }

    #[test]
    fn values_that_would_be_options_or_words_are_refused() {
        let mut problems = Vec::new();
        let n = node("{ partition: \"--wrap=rm\", options: [\"--nice 10\", \"-x\"] }");
        let o = read_slurm_block(&n, "`slurm`", &mut problems).unwrap();
        assert_eq!(o, SlurmBlock::default());
        assert_eq!(problems.len(), 3, "{problems:?}");
    }
}
