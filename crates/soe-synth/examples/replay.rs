//! Replays one generated scenario's log through the simulator and prints the replayed ego
//! against the log (development aid).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use soe_planners::LogReplayPlanner;
use soe_scenario::{AgentMode, ScenarioType};
use soe_sim::{SimConfig, simulate};
use soe_synth::families::{FamilyParams, generate_family};
use soe_synth::generate::scenario_rng;
use soe_synth::{Split, SynthConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fam = args.get(1).map_or("stopping_with_lead", |s| s.as_str());
    let idx: usize = args.get(2).map_or(0, |s| s.parse().unwrap());
    let ty = ScenarioType::CHALLENGE.into_iter().find(|t| t.name() == fam).unwrap();
    let cfg = SynthConfig::profile("default").unwrap();
    let mut rng = scenario_rng(cfg.seed, Split::Val, ty, idx);
    let s = generate_family(ty, &mut rng, &FamilyParams::default()).unwrap();
    let log = simulate(&s, &mut LogReplayPlanner, &SimConfig::nuplan(AgentMode::NonReactive));
    for st in log.steps.iter().step_by(5) {
        let e = s.ego[s.log_index(st.iteration)];
        let r = st.ego;
        let d = e.pose.inverse_transform_point(r.pose.point());
        println!(
            "it {:3} log v {:5.2} a {:5.2} | replay v {:5.2} a {:5.2} | along {:+.2} lateral {:+.2} dh {:+.3}",
            st.iteration,
            e.vx,
            e.ax,
            r.vx,
            r.ax,
            d.x,
            d.y,
            r.pose.heading - e.pose.heading
        );
    }
}
