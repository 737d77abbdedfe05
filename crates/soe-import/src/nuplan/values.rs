//! The devkit's mappings of database values: category names to agent types, light statuses,
//! the scene's roadblock list. Used by the per-frame queries and the scenario reader alike.

use soe_scenario::{AgentType, LightStatus};

/// The devkit's category names to agent types (`raw_mapping['global2local']` then
/// `local2agent_type`); anything else is an error (a `KeyError` in the devkit).
pub fn category_type(name: &str) -> Option<AgentType> {
    Some(match name {
        "vehicle" => AgentType::Vehicle,
        "pedestrian" => AgentType::Pedestrian,
        "bicycle" => AgentType::Bicycle,
        "traffic_cone" => AgentType::TrafficCone,
        "barrier" => AgentType::Barrier,
        "czone_sign" => AgentType::CzoneSign,
        "generic_object" => AgentType::GenericObject,
        _ => return None,
    })
}

/// `traffic_light_status.status` as the devkit maps it: green, yellow, red, anything else
/// unknown.
pub fn light_status(s: &str) -> LightStatus {
    match s {
        "green" => LightStatus::Green,
        "yellow" => LightStatus::Yellow,
        "red" => LightStatus::Red,
        _ => LightStatus::Unknown,
    }
}

/// `scene.roadblock_ids`: space-separated (the devkit splits on " "; commas, which the schema
/// doc mentions, are accepted too).
pub fn parse_roadblock_ids(s: &str) -> Result<Vec<i64>, String> {
    s.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| t.parse::<i64>().map_err(|_| format!("'{t}'")))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roadblock_lists() {
        assert_eq!(parse_roadblock_ids("0 1 2"), Ok(vec![0, 1, 2]));
        assert_eq!(parse_roadblock_ids(" 5,6  7 "), Ok(vec![5, 6, 7]));
        assert_eq!(parse_roadblock_ids(""), Ok(vec![]));
        assert_eq!(parse_roadblock_ids("1 x"), Err("'x'".into()));
    }

    #[test]
    fn statuses_and_categories() {
        assert_eq!(light_status("green"), LightStatus::Green);
        assert_eq!(light_status("red"), LightStatus::Red);
        assert_eq!(light_status("yellow"), LightStatus::Yellow);
        assert_eq!(light_status("unknown"), LightStatus::Unknown);
        assert_eq!(light_status("off"), LightStatus::Unknown);
        assert_eq!(category_type("czone_sign"), Some(AgentType::CzoneSign));
        assert_eq!(category_type("car"), None);
    }
}
