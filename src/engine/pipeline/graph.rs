//! The stage graph of a pipeline file: cycles (reported with their path) and the
//! topological order expansion follows.

use std::collections::{BTreeMap, BTreeSet};

use petgraph::algo::tarjan_scc;
use petgraph::graph::{DiGraph, NodeIndex};

use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::RawStage;

fn graph(stages: &[RawStage<'_>]) -> DiGraph<usize, ()> {
    let mut g = DiGraph::new();
    let nodes: Vec<NodeIndex> = (0..stages.len()).map(|i| g.add_node(i)).collect();
    let index: BTreeMap<&str, usize> = stages
        .iter()
        .enumerate()
        .map(|(i, s)| (s.id.as_str(), i))
        .collect();
    for (i, s) in stages.iter().enumerate() {
        for input in &s.inputs {
            if let Some(&u) = index.get(input.upstream.as_str()) {
                g.update_edge(nodes[u], nodes[i], ());
            }
        }
    }
    g
}

/// Reports every cycle between stages.
pub(super) fn check_cycles(stages: &[RawStage<'_>], problems: &mut Vec<Problem>) {
    let g = graph(stages);
    for scc in tarjan_scc(&g) {
        let self_loop = scc.len() == 1 && g.contains_edge(scc[0], scc[0]);
        if scc.len() < 2 && !self_loop {
            continue;
        }
        let start = *scc.iter().min_by_key(|n| g[**n]).expect("non-empty scc");
        let members: BTreeSet<NodeIndex> = scc.iter().copied().collect();
        let cycle = find_cycle(&g, start, &members);
        let names: Vec<&str> = cycle.iter().map(|n| stages[g[*n]].id.as_str()).collect();
        let s = &stages[g[start]];
        problems.push(
            Problem::new(
                s.loc,
                format!("cycle between stages: {} → {}", names.join(" → "), names[0]),
            )
            .hint("a stage cannot read its own results, directly or through others; remove one of these inputs"),
        );
    }
}

/// A path start → … → start inside one strongly connected component.
fn find_cycle(
    g: &DiGraph<usize, ()>,
    start: NodeIndex,
    members: &BTreeSet<NodeIndex>,
) -> Vec<NodeIndex> {
    let mut path = vec![start];
    let mut visited = BTreeSet::from([start]);
    fn dfs(
        g: &DiGraph<usize, ()>,
        start: NodeIndex,
        members: &BTreeSet<NodeIndex>,
        path: &mut Vec<NodeIndex>,
        visited: &mut BTreeSet<NodeIndex>,
    ) -> bool {
        let here = *path.last().expect("non-empty path");
        let mut next: Vec<NodeIndex> = g.neighbors(here).collect();
        next.sort_by_key(|n| g[*n]);
        for n in next {
            if n == start {
                return true;
            }
            if members.contains(&n) && visited.insert(n) {
                path.push(n);
                if dfs(g, start, members, path, visited) {
                    return true;
                }
                path.pop();
            }
        }
        false
    }
    dfs(g, start, members, &mut path, &mut visited);
    path
}

/// Stage indices so that every upstream precedes its consumers (file order among equals).
pub(super) fn topo_order(stages: &[RawStage<'_>]) -> Vec<usize> {
    let g = graph(stages);
    let mut indegree: Vec<usize> = g
        .node_indices()
        .map(|n| {
            g.neighbors_directed(n, petgraph::Direction::Incoming)
                .count()
        })
        .collect();
    let mut ready: BTreeSet<usize> = (0..stages.len()).filter(|&i| indegree[i] == 0).collect();
    let mut order = Vec::with_capacity(stages.len());
    while let Some(i) = ready.pop_first() {
        order.push(i);
        for n in g.neighbors(NodeIndex::new(i)) {
            let j = g[n];
            indegree[j] -= 1;
            if indegree[j] == 0 {
                ready.insert(j);
            }
        }
    }
    order
}
