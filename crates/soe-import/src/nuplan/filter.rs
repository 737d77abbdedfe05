//! The devkit's scenario-filter YAML (`scenario_filter/*.yaml`, e.g. tuplan_garage's
//! `val14_split.yaml` as it is): the keys the importer uses are `scenario_types`,
//! `scenario_tokens`, `log_names`, `map_names` and `remove_invalid_goals`; the others
//! (`_target_`, `timestamp_threshold_s`, ...) are read past.

use crate::error::ImportError;
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// The filter keys read from a scenario-filter file (`None` = the key is absent or null).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ScenarioFilter {
    /// `scenario_types`.
    pub scenario_types: Option<Vec<String>>,
    /// `scenario_tokens` (hex).
    pub scenario_tokens: Option<Vec<String>>,
    /// `log_names` (DB file stems).
    pub log_names: Option<Vec<String>>,
    /// `map_names`.
    pub map_names: Option<Vec<String>>,
    /// `remove_invalid_goals` (the devkit's default is true).
    pub remove_invalid_goals: Option<bool>,
}

fn strings(file: &Path, key: &str, y: &Yaml) -> Result<Option<Vec<String>>, ImportError> {
    match y {
        Yaml::BadValue | Yaml::Null => Ok(None),
        Yaml::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, v)| match v {
                Yaml::String(s) => Ok(s.clone()),
                Yaml::Integer(n) => Ok(n.to_string()),
                other => Err(ImportError::WrongType {
                    file: file.to_path_buf(),
                    place: format!("{key}[{i}]"),
                    expected: "a string",
                    found: format!("{other:?}"),
                }),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some),
        other => Err(ImportError::WrongType {
            file: file.to_path_buf(),
            place: key.into(),
            expected: "a list of strings",
            found: format!("{other:?}"),
        }),
    }
}

/// Parses scenario-filter YAML text (`file` names it in errors).
pub fn parse_scenario_filter(file: &Path, text: &str) -> Result<ScenarioFilter, ImportError> {
    let docs = YamlLoader::load_from_str(text).map_err(|e| ImportError::Malformed {
        file: file.to_path_buf(),
        format: "YAML",
        place: format!("line {} column {}", e.marker().line(), e.marker().col() + 1),
        reason: e.to_string(),
    })?;
    let Some(doc) = docs.first() else { return Ok(ScenarioFilter::default()) };
    if !matches!(doc, Yaml::Hash(_)) {
        return Err(ImportError::WrongType {
            file: file.to_path_buf(),
            place: "document".into(),
            expected: "a mapping of filter keys",
            found: format!("{doc:?}"),
        });
    }
    let remove_invalid_goals = match &doc["remove_invalid_goals"] {
        Yaml::Boolean(b) => Some(*b),
        Yaml::BadValue | Yaml::Null => None,
        other => {
            return Err(ImportError::WrongType {
                file: file.to_path_buf(),
                place: "remove_invalid_goals".into(),
                expected: "true or false",
                found: format!("{other:?}"),
            });
        }
    };
    Ok(ScenarioFilter {
        scenario_types: strings(file, "scenario_types", &doc["scenario_types"])?,
        scenario_tokens: strings(file, "scenario_tokens", &doc["scenario_tokens"])?,
        log_names: strings(file, "log_names", &doc["log_names"])?,
        map_names: strings(file, "map_names", &doc["map_names"])?,
        remove_invalid_goals,
    })
}

/// Reads a scenario-filter YAML file.
pub fn read_scenario_filter(file: &Path) -> Result<ScenarioFilter, ImportError> {
    parse_scenario_filter(file, &ImportError::read_text(file)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layout of tuplan_garage's `val14_split.yaml` (its head and tail, abridged token
    /// list).
    const VAL14_LIKE: &str =
        "_target_: nuplan.planning.scenario_builder.scenario_filter.ScenarioFilter
_convert_: 'all'

scenario_types: # List of scenario types to include
  - starting_left_turn
  - stationary_in_traffic

scenario_tokens:
  - '026c317cfdcf519a'
  - '9f809bb88fb7584f'

log_names: null
map_names: null
num_scenarios_per_type: null
timestamp_threshold_s: 15
speed_noise_tolerance: null         # Value at or below which a speed change is noise.

expand_scenarios: false
remove_invalid_goals: true
shuffle: false
";

    #[test]
    fn reads_the_val14_layout() {
        let f = parse_scenario_filter(Path::new("val14_split.yaml"), VAL14_LIKE).unwrap();
        assert_eq!(f.scenario_types.unwrap(), vec!["starting_left_turn", "stationary_in_traffic"]);
        assert_eq!(f.scenario_tokens.unwrap(), vec!["026c317cfdcf519a", "9f809bb88fb7584f"]);
        assert_eq!(f.log_names, None);
        assert_eq!(f.remove_invalid_goals, Some(true));
    }

    #[test]
    fn bad_yaml_is_named() {
        let e = parse_scenario_filter(Path::new("f.yaml"), "scenario_tokens: [a, b").unwrap_err();
        assert!(matches!(e, ImportError::Malformed { format: "YAML", .. }), "{e}");
        let e = parse_scenario_filter(Path::new("f.yaml"), "scenario_tokens: 5").unwrap_err();
        assert!(
            matches!(&e, ImportError::WrongType { place, .. } if place == "scenario_tokens"),
            "{e}"
        );
        let e = parse_scenario_filter(Path::new("f.yaml"), "scenario_tokens: [[1]]").unwrap_err();
        assert!(
            matches!(&e, ImportError::WrongType { place, .. } if place == "scenario_tokens[0]"),
            "{e}"
        );
    }
}
