//! Which instances go out together as one `sbatch --array`, and after what.
//!
//! The instances of one stage that wait on the same upstream jobs form one array whose
//! elements wait on all of them (`afterok`). Where each instance waits on exactly one element
//! of each of the same upstream arrays, with the same task number in all of them (a chain of
//! per-point stages), the instances form an array with those task numbers, each element after
//! its corresponding element only (`aftercorr`): a failed element then holds back its own
//! chain and nothing else. Task numbers stay below the cluster's `MaxArraySize`.

use std::collections::{BTreeMap, BTreeSet};

use crate::backends::slurm::queue::JobId;

/// A job an instance waits on: a plain job, or one task of an array.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct JobRef {
    /// The job, or the array's job.
    pub(crate) job: JobId,
    /// The task, for an element of an array.
    pub(crate) task: Option<u32>,
}

impl JobRef {
    /// Reads a job id as the queue prints it: `123` or `123_4`.
    pub(crate) fn parse(id: &str) -> JobRef {
        match id.split_once('_') {
            Some((job, task)) if task.parse::<u32>().is_ok() => JobRef {
                job: job.to_string(),
                task: task.parse().ok(),
            },
            _ => JobRef {
                job: id.to_string(),
                task: None,
            },
        }
    }
}

/// An instance ready to go out: every upstream it waits on has a job.
#[derive(Clone, Debug)]
pub(crate) struct Ready {
    /// Its index in the pipeline.
    pub(crate) index: usize,
    /// What must match for instances to share a job script: the stage and its sbatch options.
    pub(crate) class: String,
    /// The jobs it waits on.
    pub(crate) upstream: Vec<JobRef>,
}

/// What an array's elements wait on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum After {
    /// Every element after all of these (ids as the queue prints them).
    Ok(Vec<String>),
    /// Each element after the element with its task number in each of these arrays, and
    /// after all of the jobs listed second.
    Corr(Vec<JobId>, Vec<String>),
}

impl After {
    /// The `--dependency` value, if there is one.
    pub(crate) fn dependency(&self) -> Option<String> {
        match self {
            After::Ok(ids) if ids.is_empty() => None,
            After::Ok(ids) => Some(format!("afterok:{}", ids.join(":"))),
            After::Corr(jobs, all) if all.is_empty() => {
                Some(format!("aftercorr:{}", jobs.join(":")))
            }
            After::Corr(jobs, all) => Some(format!(
                "aftercorr:{},afterok:{}",
                jobs.join(":"),
                all.join(":")
            )),
        }
    }
}

/// One `sbatch`: its elements as (task number, instance), or a single instance.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Group {
    pub(crate) class: String,
    pub(crate) after: After,
    /// (task, instance), by task; one element is a plain job.
    pub(crate) elements: Vec<(u32, usize)>,
}

impl Group {
    /// Whether it goes out as an array.
    pub(crate) fn is_array(&self) -> bool {
        self.elements.len() > 1
    }

    /// The id the queue gives the element with `task` once the group went out as `job`.
    pub(crate) fn element_job(&self, job: &str, task: u32) -> String {
        if self.is_array() {
            format!("{job}_{task}")
        } else {
            job.to_string()
        }
    }

    /// The first `n` elements as a group of their own, the rest left in `self`.
    pub(crate) fn split_off_front(&mut self, n: usize) -> Group {
        let rest = self.elements.split_off(n.min(self.elements.len()));
        let front = std::mem::replace(&mut self.elements, rest);
        Group {
            class: self.class.clone(),
            after: self.after.clone(),
            elements: front,
        }
    }
}

/// Groups `ready` (in pipeline order) into sbatch calls. `tasks_of` says how many elements an
/// array job of this run has (an instance waiting on all of them waits on the array);
/// `max_array` is the cluster's `MaxArraySize`.
pub(crate) fn group(
    ready: &[Ready],
    tasks_of: impl Fn(&JobId) -> Option<usize>,
    max_array: u32,
) -> Vec<Group> {
    let max_array = max_array.max(1);
    // Corresponding elements: class, upstream arrays and other jobs → task → instances.
    type CorrKey = (String, Vec<JobId>, Vec<String>);
    let mut corr: BTreeMap<CorrKey, BTreeMap<u32, Vec<usize>>> = BTreeMap::new();
    let mut ok: BTreeMap<(String, Vec<String>), Vec<usize>> = BTreeMap::new();
    for r in ready {
        if let Some((jobs, task, others)) = corresponding(&r.upstream, &tasks_of) {
            corr.entry((r.class.clone(), jobs, others))
                .or_default()
                .entry(task)
                .or_default()
                .push(r.index);
        } else {
            let after = waits_on(&r.upstream, &tasks_of);
            ok.entry((r.class.clone(), after))
                .or_default()
                .push(r.index);
        }
    }
    let mut groups = Vec::new();
    for ((class, jobs, others), by_task) in corr {
        // The k-th instance of each task goes to the k-th array.
        let rounds = by_task.values().map(Vec::len).max().unwrap_or(0);
        for k in 0..rounds {
            let elements: Vec<(u32, usize)> = by_task
                .iter()
                .filter_map(|(&t, is)| is.get(k).map(|&i| (t, i)))
                .collect();
            let after = if elements.len() == 1 {
                let t = elements[0].0;
                let mut ids: Vec<String> = jobs.iter().map(|j| format!("{j}_{t}")).collect();
                ids.extend(others.iter().cloned());
                After::Ok(ids)
            } else {
                After::Corr(jobs.clone(), others.clone())
            };
            groups.push(Group {
                class: class.clone(),
                after,
                elements,
            });
        }
    }
    for ((class, after), instances) in ok {
        for chunk in instances.chunks(max_array as usize) {
            groups.push(Group {
                class: class.clone(),
                after: After::Ok(after.clone()),
                elements: chunk
                    .iter()
                    .enumerate()
                    .map(|(t, &i)| (t as u32, i))
                    .collect(),
            });
        }
    }
    // In pipeline order, so that upstream arrays go out first.
    groups.sort_by_key(|g| g.elements.iter().map(|e| e.1).min());
    groups
}

/// The upstream arrays to follow element by element, the task number, and the other jobs to
/// wait on. The task number is that of the element of the largest upstream array; the
/// elements with that number in other arrays of its size correspond too (a chain), everything
/// else is waited on as it is. `None` when no upstream is an array's element.
fn corresponding(
    upstream: &[JobRef],
    tasks_of: &impl Fn(&JobId) -> Option<usize>,
) -> Option<(Vec<JobId>, u32, Vec<String>)> {
    let pivot = upstream
        .iter()
        .filter(|u| u.task.is_some())
        .max_by(|a, b| {
            let size = |u: &JobRef| tasks_of(&u.job).unwrap_or(0);
            size(a).cmp(&size(b)).then_with(|| b.job.cmp(&a.job))
        })?;
    let task = pivot.task?;
    // An array waited on at several elements is waited on element by element, not followed.
    let mut refs_of: BTreeMap<&JobId, usize> = BTreeMap::new();
    for u in upstream {
        *refs_of.entry(&u.job).or_default() += 1;
    }
    let size = tasks_of(&pivot.job);
    let follows =
        |u: &JobRef| u.task == Some(task) && refs_of[&u.job] == 1 && tasks_of(&u.job) == size;
    if !follows(pivot) {
        return None;
    }
    let jobs: Vec<JobId> = upstream
        .iter()
        .filter(|u| follows(u))
        .map(|u| u.job.clone())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let rest: Vec<JobRef> = upstream.iter().filter(|u| !follows(u)).cloned().collect();
    Some((jobs, task, waits_on(&rest, tasks_of)))
}

/// The ids to wait on: an array whose every element is waited on, as the array.
fn waits_on(upstream: &[JobRef], tasks_of: &impl Fn(&JobId) -> Option<usize>) -> Vec<String> {
    let mut by_job: BTreeMap<&JobId, BTreeSet<Option<u32>>> = BTreeMap::new();
    for u in upstream {
        by_job.entry(&u.job).or_default().insert(u.task);
    }
    let mut ids = Vec::new();
    for (job, tasks) in by_job {
        if tasks.contains(&None) || tasks_of(job) == Some(tasks.len()) {
            ids.push(job.clone());
        } else {
            ids.extend(tasks.into_iter().flatten().map(|t| format!("{job}_{t}")));
        }
    }
    ids
}

/// `--array`'s value for these task numbers: ranges where they run on (`0-99,120,130-131`).
pub(crate) fn task_list(elements: &[(u32, usize)]) -> String {
    let tasks: Vec<u32> = elements.iter().map(|e| e.0).collect();
    runs(&tasks, |a, b| *b == a + 1)
        .into_iter()
        .map(|(s, e)| {
            if s == e {
                tasks[s].to_string()
            } else {
                format!("{}-{}", tasks[s], tasks[e])
            }
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// The elements as a job reads them (`__slurm-job --elements`): `task:instance` pairs, and
/// `task:instance+n` for n more where both run on by one.
pub(crate) fn element_list(elements: &[(u32, usize)]) -> String {
    runs(elements, |a, b| b.0 == a.0 + 1 && b.1 == a.1 + 1)
        .into_iter()
        .map(|(s, e)| {
            let (t, i) = elements[s];
            if s == e {
                format!("{t}:{i}")
            } else {
                format!("{t}:{i}+{}", e - s)
            }
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// The instance of task `task` in an [`element_list`].
pub(crate) fn instance_of(list: &str, task: u32) -> Result<usize, String> {
    for part in list.split(',') {
        let bad = || format!("`{part}` of `--elements` is not `task:instance[+n]`");
        let (t, rest) = part.split_once(':').ok_or_else(bad)?;
        let (i, n) = rest.split_once('+').unwrap_or((rest, "0"));
        let (t, i, n): (u32, usize, u32) = (
            t.parse().map_err(|_| bad())?,
            i.parse().map_err(|_| bad())?,
            n.parse().map_err(|_| bad())?,
        );
        if (t..=t.saturating_add(n)).contains(&task) {
            return Ok(i + (task - t) as usize);
        }
    }
    Err(format!("task {task} is not one of this array's elements"))
}

/// Maximal runs of `items` where each next item `follows` the one before: (start, end).
fn runs<T>(items: &[T], follows: impl Fn(&T, &T) -> bool) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for n in 0..items.len() {
        match out.last_mut() {
            Some(run) if follows(&items[run.1], &items[n]) => run.1 = n,
            _ => out.push((n, n)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ready(index: usize, class: &str, upstream: &[&str]) -> Ready {
        Ready {
            index,
            class: class.to_string(),
            upstream: upstream.iter().map(|u| JobRef::parse(u)).collect(),
        }
    }

    #[test]
    fn instances_without_upstream_make_one_array_split_at_the_cluster_limit() {
        let r: Vec<Ready> = (0..2500).map(|i| ready(i, "s", &[])).collect();
        let g = group(&r, |_| None, 1001);
        assert_eq!(
            g.iter().map(|g| g.elements.len()).collect::<Vec<_>>(),
            [1001, 1001, 498]
        );
        assert!(g.iter().all(|g| g.after == After::Ok(vec![])));
        assert!(g.iter().all(|g| g.elements.iter().all(|e| e.0 < 1001)));
        assert_eq!(task_list(&g[2].elements), "0-497");
        assert_eq!(element_list(&g[2].elements), "0:2002+497");
    }

    #[test]
    fn a_chain_of_per_point_stages_waits_element_by_element() {
        let r: Vec<Ready> = (0..10)
            .map(|t| ready(100 + t, "s2", &[&format!("7_{t}")]))
            .collect();
        let g = group(&r, |_| Some(10), 1001);
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].after.dependency().unwrap(), "aftercorr:7");
        assert_eq!(g[0].elements[3], (3, 103));
        // A missing element (its instance was cached) leaves a gap in the task numbers.
        let g = group(
            &[r[0].clone(), r[2].clone(), r[3].clone()],
            |_| Some(10),
            1001,
        );
        assert_eq!(task_list(&g[0].elements), "0,2-3");
        assert_eq!(instance_of(&element_list(&g[0].elements), 2).unwrap(), 102);
    }

    #[test]
    fn a_stage_waiting_on_a_whole_array_waits_on_the_array_and_partial_ones_on_elements() {
        let all: Vec<String> = (0..4).map(|t| format!("9_{t}")).collect();
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        let g = group(&[ready(50, "r", &all)], |_| Some(4), 1001);
        assert_eq!(g[0].after, After::Ok(vec!["9".to_string()]));
        let g = group(&[ready(50, "r", &["9_0", "9_1", "12"])], |_| Some(4), 1001);
        assert_eq!(g[0].after.dependency().unwrap(), "afterok:12:9_0:9_1");
        assert!(!g[0].is_array());
    }

    #[test]
    fn two_instances_per_upstream_element_make_two_corresponding_arrays() {
        let r = [
            ready(20, "s", &["5_0"]),
            ready(21, "s", &["5_0"]),
            ready(22, "s", &["5_1"]),
            ready(23, "s", &["5_1"]),
        ];
        let g = group(&r, |_| Some(2), 1001);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].elements, [(0, 20), (1, 22)]);
        assert_eq!(g[1].elements, [(0, 21), (1, 23)]);
        assert!(
            g.iter()
                .all(|g| g.after == After::Corr(vec!["5".into()], vec![]))
        );
    }

    #[test]
    fn corresponding_elements_also_wait_on_the_plain_jobs_they_share() {
        let r: Vec<Ready> = (0..6)
            .map(|t| ready(30 + t, "d", &[&format!("5_{t}"), &format!("6_{t}"), "3"]))
            .collect();
        let g = group(&r, |_| Some(6), 1001);
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].after.dependency().unwrap(), "aftercorr:5:6,afterok:3");
        // A cross product (models × blocks) follows the larger array and waits on the other
        // one's element whole: one array per block.
        let r: Vec<Ready> = (0..8)
            .map(|n| {
                ready(
                    50 + n,
                    "l",
                    &[&format!("5_{}", n % 4), &format!("8_{}", n / 4)],
                )
            })
            .collect();
        let g = group(&r, |j| Some(if j == "5" { 4 } else { 2 }), 1001);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].after.dependency().unwrap(), "aftercorr:5,afterok:8_0");
        assert_eq!(g[1].after.dependency().unwrap(), "aftercorr:5,afterok:8_1");
        assert_eq!(g[1].elements, [(0, 54), (1, 55), (2, 56), (3, 57)]);
    }

    #[test]
    fn classes_never_share_a_script_and_groups_keep_pipeline_order() {
        let r = [ready(3, "b", &[]), ready(1, "a", &[]), ready(2, "a", &[])];
        let g = group(&r, |_| None, 1001);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].elements, [(0, 1), (1, 2)]);
        assert_eq!(g[1].elements, [(0, 3)]);
    }

    #[test]
    fn element_lists_read_back_and_bad_ones_are_errors() {
        let e = [(0, 4), (1, 5), (2, 9), (5, 10), (6, 11)];
        let l = element_list(&e);
        assert_eq!(l, "0:4+1,2:9,5:10+1");
        for (t, i) in e {
            assert_eq!(instance_of(&l, t).unwrap(), i);
        }
        assert!(instance_of(&l, 3).is_err());
        assert!(instance_of("x:1", 0).is_err());
        assert_eq!(JobRef::parse("12_3").task, Some(3));
        assert_eq!(JobRef::parse("12").task, None);
    }
}
