//! A Foxglove layout for a team's log (`slung export LOG --layout OUT.json`): a team's columns
//! are named by its vehicles, so its layout is made for the team rather than shipped. The 3D
//! panel follows the first vehicle's frame; the plots show the load's position and, per
//! vehicle, its cable's tension, its height and its roll and pitch (`/slung/team` columns).
//! A single vehicle's layout is `docs/foxglove-layout.json`.

use serde_json::{Value, json};

use crate::log::recorder::{SCENE_TOPIC, TEAM_TOPIC};

/// A Plot panel of `/slung/team` columns, each `(column, label)`.
fn plot(title: &str, series: impl IntoIterator<Item = (String, String)>) -> Value {
    let paths: Vec<Value> = series
        .into_iter()
        .map(|(column, label)| {
            json!({
                "value": format!("{TEAM_TOPIC}.{column}"),
                "enabled": true,
                "timestampMethod": "receiveTime",
                "label": label,
            })
        })
        .collect();
    json!({ "title": title, "paths": paths, "showLegend": true, "legendDisplay": "floating", "isSynced": true, "xAxisVal": "timestamp" })
}

/// The layout for a team of vehicles `names` (in the team's order; at least one).
pub fn team_layout(names: &[String]) -> Value {
    let per_vehicle =
        |what: &str| -> Vec<(String, String)> { names.iter().map(|n| (format!("{n}_{what}"), n.clone())).collect() };
    let tilts: Vec<(String, String)> = names
        .iter()
        .flat_map(|n| [(format!("{n}_roll"), format!("{n} roll")), (format!("{n}_pitch"), format!("{n} pitch"))])
        .collect();
    let load = ["x", "y", "z"].map(|a| (format!("load_{a}"), format!("load {a}")));
    json!({
        "configById": {
            "3D!team": {
                "cameraState": { "distance": 5, "perspective": true, "phi": 55, "thetaOffset": 30, "fovy": 45, "near": 0.01, "far": 500 },
                "followMode": "follow-position",
                "followTf": names.first().cloned().unwrap_or_else(|| "world".into()),
                "scene": { "enableStats": false },
                "transforms": {},
                "topics": { SCENE_TOPIC: { "visible": true } },
                "layers": {
                    "grid": { "visible": true, "frameLocked": true, "label": "Grid", "instanceId": "grid", "layerId": "foxglove.Grid", "frameId": "world", "size": 20, "divisions": 20, "lineWidth": 1, "color": "#248eff" }
                }
            },
            "Plot!load": plot("Load position (m)", load),
            "Plot!tension": plot("Cable tensions (N)", per_vehicle("tension")),
            "Plot!height": plot("Vehicle heights (m)", per_vehicle("z")),
            "Plot!tilt": plot("Vehicle roll and pitch (rad)", tilts),
        },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": { "speed": 1 },
        "layout": {
            "direction": "row",
            "first": "3D!team",
            "second": {
                "direction": "column",
                "first": { "direction": "column", "first": "Plot!load", "second": "Plot!tension", "splitPercentage": 50 },
                "second": { "direction": "column", "first": "Plot!height", "second": "Plot!tilt", "splitPercentage": 50 },
                "splitPercentage": 50
            },
            "splitPercentage": 55
        }
    })
}

#[cfg(test)]
mod tests {
    /// The 3D panel shows the scene topic by its name and follows the first vehicle; every
    /// vehicle has a tension series.
    #[test]
    fn the_layout_names_the_scene_topic_and_every_vehicle() {
        let names = ["a".to_string(), "b".to_string()];
        let layout = super::team_layout(&names);
        let three_d = &layout["configById"]["3D!team"];
        assert!(three_d["topics"]["/slung/scene"]["visible"].as_bool().unwrap());
        assert_eq!(three_d["followTf"], "a");
        let tension: Vec<&str> = layout["configById"]["Plot!tension"]["paths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["value"].as_str().unwrap())
            .collect();
        assert_eq!(tension, ["/slung/team.a_tension", "/slung/team.b_tension"]);
    }
}
