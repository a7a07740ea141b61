//! Which stages a run needs: the dependency graph from goals to stages.
//!
//! ```text
//!   shape ──► slice ──► thermal ──► compensate
//!     │                    │
//!     └──────────────► sinter ──► pack ──► verdict
//!                                          └────► flow
//!                 (thermal only when the packed print is uncompensated)
//!   report ◄── every stage the goals reach, and the report needs them all
//! ```
//! A goal pulls in its stage and, transitively, that stage's inputs; nothing else runs. A
//! compensated print sinters to nominal size, so its packing needs neither the slicer nor the
//! thermal stage: that branch is skipped.

use super::scene::{Goal, Scene};
use serde::Serialize;
use std::fmt;

/// The stages of a run, in the order they execute.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StageId {
    Shape,
    Slice,
    Thermal,
    Compensate,
    Sinter,
    Pack,
    Verdict,
    Flow,
    Report,
}

impl StageId {
    pub const ALL: [StageId; 9] = [
        StageId::Shape,
        StageId::Slice,
        StageId::Thermal,
        StageId::Compensate,
        StageId::Sinter,
        StageId::Pack,
        StageId::Verdict,
        StageId::Flow,
        StageId::Report,
    ];

    pub fn name(self) -> &'static str {
        match self {
            StageId::Shape => "shape",
            StageId::Slice => "slice",
            StageId::Thermal => "thermal",
            StageId::Compensate => "compensate",
            StageId::Sinter => "sinter",
            StageId::Pack => "pack",
            StageId::Verdict => "verdict",
            StageId::Flow => "flow",
            StageId::Report => "report",
        }
    }

    /// Direct inputs of a stage in this scene.
    pub fn inputs(self, scene: &Scene) -> Vec<StageId> {
        match self {
            StageId::Shape => vec![],
            StageId::Slice => vec![StageId::Shape],
            StageId::Thermal => vec![StageId::Slice],
            StageId::Compensate => vec![StageId::Shape, StageId::Thermal],
            StageId::Sinter => {
                if scene.packing.compensated {
                    vec![StageId::Shape]
                } else {
                    vec![StageId::Shape, StageId::Thermal]
                }
            }
            StageId::Pack => vec![StageId::Sinter],
            StageId::Verdict => vec![StageId::Pack],
            StageId::Flow => vec![StageId::Pack],
            // The report shows everything the scene can produce; the flow (minutes beyond the
            // fast preset) only when the scene asks for the permeability.
            StageId::Report => {
                let mut all = vec![
                    StageId::Shape,
                    StageId::Slice,
                    StageId::Thermal,
                    StageId::Compensate,
                ];
                if scene.part.stl.is_none() {
                    all.extend([StageId::Sinter, StageId::Pack]);
                    if scene.verdict.design_load_kpa.is_some() {
                        all.push(StageId::Verdict);
                    }
                    if scene.goals.contains(&Goal::Permeability) {
                        all.push(StageId::Flow);
                    }
                }
                all
            }
        }
    }
}

impl fmt::Display for StageId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The stage that produces a goal.
pub fn stage_of(goal: Goal) -> StageId {
    match goal {
        Goal::Stl => StageId::Shape,
        Goal::Gcode => StageId::Slice,
        Goal::Thermal => StageId::Thermal,
        Goal::CompensatedStl => StageId::Compensate,
        Goal::Packing => StageId::Pack,
        Goal::Verdict => StageId::Verdict,
        Goal::Permeability => StageId::Flow,
        Goal::Report => StageId::Report,
    }
}

/// Every stage the scene's goals need, in execution order.
pub fn plan(scene: &Scene) -> Vec<StageId> {
    let mut needed = std::collections::BTreeSet::new();
    let mut stack: Vec<StageId> = scene.goals.iter().map(|g| stage_of(*g)).collect();
    while let Some(s) = stack.pop() {
        if needed.insert(s) {
            stack.extend(s.inputs(scene));
        }
    }
    // BTreeSet iterates in the enum's order, which is a topological order of the graph.
    needed.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use StageId::*;

    fn scene(goals: &str, extra: &str) -> Scene {
        let text = format!(
            "goals = [{goals}]\n[part]\nshape = \"tetrahedron\"\n[verdict]\ndesign_load_kpa = 100\n{extra}"
        );
        Scene::parse(&text, "test", None).unwrap()
    }

    #[test]
    fn each_goal_alone_runs_only_its_stages() {
        assert_eq!(plan(&scene("\"stl\"", "")), vec![Shape]);
        assert_eq!(plan(&scene("\"gcode\"", "")), vec![Shape, Slice]);
        assert_eq!(plan(&scene("\"thermal\"", "")), vec![Shape, Slice, Thermal]);
        assert_eq!(
            plan(&scene("\"compensated_stl\"", "")),
            vec![Shape, Slice, Thermal, Compensate]
        );
        // A compensated print sinters to nominal size: no slicer or thermal stage for packing.
        assert_eq!(plan(&scene("\"packing\"", "")), vec![Shape, Sinter, Pack]);
        assert_eq!(
            plan(&scene("\"verdict\"", "")),
            vec![Shape, Sinter, Pack, Verdict]
        );
        // The uncompensated print shrinks by the thermal prediction, which needs the slicer.
        assert_eq!(
            plan(&scene("\"verdict\"", "[packing]\ncompensated = false\n")),
            vec![Shape, Slice, Thermal, Sinter, Pack, Verdict]
        );
        assert_eq!(
            plan(&scene("\"permeability\"", "")),
            vec![Shape, Sinter, Pack, Flow]
        );
        // The report leaves the flow out unless the permeability is asked for.
        let all_but_flow: Vec<StageId> = StageId::ALL
            .iter()
            .copied()
            .filter(|s| *s != Flow)
            .collect();
        assert_eq!(plan(&scene("\"report\"", "")), all_but_flow);
        assert_eq!(
            plan(&scene("\"report\", \"permeability\"", "")),
            StageId::ALL.to_vec()
        );
        assert_eq!(plan(&scene("\"gcode\", \"stl\"", "")), vec![Shape, Slice]);
    }

    #[test]
    fn an_stl_part_never_reaches_the_dem() {
        let s = Scene::parse(
            "goals = [\"report\"]\n[part]\nstl = \"x.stl\"\n",
            "test",
            None,
        )
        .unwrap();
        assert_eq!(plan(&s), vec![Shape, Slice, Thermal, Compensate, Report]);
    }
}
