//! Writes test nuPlan data (log DBs + GeoPackage maps) from soe scenarios, for trying
//! `cargo xtask import nuplan` without the licence-walled download:
//!
//! ```sh
//! cargo run --release -p soe-import --example write_nuplan_fixture -- runs/nuplan-fixture
//! cargo xtask import nuplan --db runs/nuplan-fixture/db --maps runs/nuplan-fixture/maps --out runs/nuplan-fixture/scenarios
//! ```
//!
//! Four logs: the builder's red-light stop and red-light pass (with a vehicle, a pedestrian
//! and a cone), and the synthetic world's straight-through and left-turn junctions (tiny
//! profile, val split).

use soe_import::nuplan::write::{WriteOptions, write_nuplan};
use soe_scenario::builder::red_light_scenario;
use soe_scenario::{Scenario, ScenarioType};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out =
        PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "runs/nuplan-fixture".into()));
    let cfg = soe_synth::SynthConfig::profile("tiny")?;
    let mut scenarios: Vec<Scenario> = vec![red_light_scenario(30.0), red_light_scenario(4.0)];
    for family in [
        ScenarioType::StartingStraightTrafficLightIntersectionTraversal,
        ScenarioType::StartingLeftTurn,
    ] {
        let mut s = soe_synth::generate::generate_one(&cfg, soe_synth::Split::Val, family, 0)?;
        s.map.name = format!("synth-{}", family.name());
        scenarios.push(s);
    }
    for (i, s) in scenarios.iter().enumerate() {
        let opts = WriteOptions { seed: i as u64 + 1, ..WriteOptions::default() };
        let log = format!("2021.06.0{}.12.00.00_veh-0_0000{i}", i + 1);
        let (db, token) = write_nuplan(s, &out.join("db"), &log, &out.join("maps"), &opts)?;
        println!(
            "{}: {} -> {} (scenario token {token})",
            s.id,
            s.scenario_type.name(),
            db.display()
        );
    }
    Ok(())
}
