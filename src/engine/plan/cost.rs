//! What a plan will cost, from what earlier runs took: each instance that would run is
//! estimated by the recorded duration of the same instance in the pipeline's latest run,
//! else the mean of its stage's instances there, else the mean of its kind's.

use std::collections::HashMap;

use crate::engine::fingerprint::Fingerprint;
use crate::engine::store::{Journal, Store};

/// Recorded durations of a pipeline's latest run, by instance, stage and kind.
#[derive(Default)]
pub(super) struct History {
    by_instance: HashMap<String, f64>,
    by_stage: HashMap<String, (f64, usize)>,
    by_kind: HashMap<String, (f64, usize)>,
}

/// The stage id an instance name starts with (`train[seed=1]` → `train`).
fn stage_of(name: &str) -> &str {
    name.split_once('[').map_or(name, |(stage, _)| stage)
}

impl History {
    /// Counts one recorded duration of instance `name` (of `kind`).
    pub(super) fn add(&mut self, name: &str, kind: &str, secs: f64) {
        self.by_instance.insert(name.to_string(), secs);
        for (map, key) in [
            (&mut self.by_stage, stage_of(name).to_string()),
            (&mut self.by_kind, kind.to_string()),
        ] {
            let slot = map.entry(key).or_insert((0.0, 0));
            slot.0 += secs;
            slot.1 += 1;
        }
    }

    /// The durations recorded for the instances of `last` that `store` still holds;
    /// `seen` holds (duration, kind) of the records the plan already read, by fingerprint,
    /// so only the others are read here.
    pub(super) fn of(
        store: &dyn Store,
        last: Option<&Journal>,
        seen: &HashMap<Fingerprint, (f64, String)>,
    ) -> History {
        let mut h = History::default();
        for e in last.iter().flat_map(|j| &j.instances) {
            let Some(fp) = e.fingerprint else { continue };
            let known = seen.get(&fp).cloned().or_else(|| {
                let r = store.record(&fp).ok().flatten()?;
                Some((r.duration_s, r.key.kind))
            });
            let Some((secs, kind)) = known else { continue };
            h.add(&e.name, &kind, secs);
        }
        h
    }

    /// The estimated seconds of instance `name` of stage `stage` and kind `kind`.
    pub(super) fn estimate(&self, name: &str, stage: &str, kind: &str) -> Option<f64> {
        let mean = |m: &HashMap<String, (f64, usize)>, k: &str| {
            #[expect(clippy::cast_precision_loss, reason = "instance counts are small")]
            m.get(k).map(|(sum, n)| sum / *n as f64)
        };
        self.by_instance
            .get(name)
            .copied()
            .or_else(|| mean(&self.by_stage, stage))
            .or_else(|| mean(&self.by_kind, kind))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_instance_is_estimated_by_itself_then_its_stage_then_its_kind() {
        let mut h = History::default();
        h.by_instance.insert("train[seed=1]".into(), 10.0);
        h.by_stage.insert("train".into(), (30.0, 2));
        h.by_kind.insert("pendulum.train".into(), (100.0, 4));
        assert_eq!(
            h.estimate("train[seed=1]", "train", "pendulum.train"),
            Some(10.0)
        );
        assert_eq!(
            h.estimate("train[seed=9]", "train", "pendulum.train"),
            Some(15.0)
        );
        assert_eq!(h.estimate("fit", "fit", "pendulum.train"), Some(25.0));
        assert_eq!(h.estimate("x", "x", "demo.fit"), None);
        assert_eq!(stage_of("a[b=1,c=[2]]"), "a");
    }
}
