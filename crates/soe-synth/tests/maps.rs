//! Seeded maps, many of them: valid for soe-scenario, lane graph consistent, drivable area
//! covering every lane, stop lines at the connectors they guard, lights grouped.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_scenario::geometry::{distance_to_polygon, distance_to_segment};
use soe_synth::maps::{check::check_lane_graph, random_map};
use soe_synth::{Rng, Shift};

#[test]
fn random_maps_are_valid_and_consistent() {
    let mut roads = 0;
    for seed in 0..300u64 {
        let shift = if seed % 3 == 0 { Shift::test_default() } else { Shift::none() };
        let m = random_map(&mut Rng::new(seed), &shift).unwrap();
        let map = &m.map;
        let v = soe_scenario::validate_map(map);
        assert!(v.is_empty(), "seed {seed}: {:?}", v.first());
        let g = check_lane_graph(map);
        assert!(g.is_empty(), "seed {seed}: {g:?}");
        // Every centreline point lies on the drivable area.
        let centrelines = map
            .lanes
            .iter()
            .map(|l| (l.id, &l.centerline))
            .chain(map.lane_connectors.iter().map(|c| (c.id, &c.centerline)));
        for (id, line) in centrelines {
            for p in line {
                let d = map
                    .drivable_area
                    .iter()
                    .map(|poly| distance_to_polygon(poly, *p))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    d < 0.01,
                    "seed {seed}: lane {id} point {p:?} is {d} m off the drivable area"
                );
            }
        }
        // Signalised connectors have a group and start at their stop line.
        for c in &map.lane_connectors {
            assert_eq!(c.has_traffic_light, c.signal_group.is_some());
            for sl in &c.stop_lines {
                let poly = &map.stop_lines.iter().find(|s| s.id == *sl).unwrap().polygon;
                assert!(distance_to_polygon(poly, c.centerline[0]) < 0.6, "seed {seed}");
            }
        }
        // Every crosswalk crosses a lane or connector: some centreline segment passes over
        // its centre.
        for cw in &map.crosswalks {
            let n = cw.polygon.len() as f64;
            let c = cw.polygon.iter().fold(soe_scenario::Point::ZERO, |a, p| a + *p) / n;
            let lines = map
                .lanes
                .iter()
                .map(|l| &l.centerline)
                .chain(map.lane_connectors.iter().map(|l| &l.centerline));
            let near = lines
                .flat_map(|l| l.windows(2).map(|w| distance_to_segment(c, w[0], w[1])))
                .fold(f64::INFINITY, f64::min);
            assert!(near < 4.0, "seed {seed}: crosswalk {} is {near} m from any lane", cw.id);
        }
        roads += usize::from(map.lane_connectors.iter().all(|c| !c.has_traffic_light));
    }
    // Both layouts occur.
    assert!(roads > 60 && roads < 240, "{roads} roads of 300");
}
