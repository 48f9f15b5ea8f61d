//! Invalid model files give errors that name the file, the JSON path and the line.

mod common;
use natcoord::{Model, ModelError};

fn example_text() -> String {
    common::model_json()
}

fn err(text: &str) -> String {
    match Model::from_json_str(text, "bad.json") {
        Ok(_) => panic!("accepted an invalid model"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_json_names_file_and_line() {
    let mut t = example_text();
    let pos = t.find("\"mass\": 1.5").expect("B2 mass");
    t.replace_range(pos..pos + 11, "\"mass\": 1.5,,");
    let line = t[..pos].matches('\n').count() + 1;
    let e = Model::from_json_str(&t, "bad.json").expect_err("error");
    match &e {
        ModelError::Json { file, line: l, .. } => {
            assert_eq!(file, "bad.json");
            assert_eq!(*l, line);
        }
        other => panic!("wrong error {other}"),
    }
}

#[test]
fn unknown_body_in_joint_names_the_path_and_line() {
    let t = example_text().replacen("\"parent\": \"B2\"", "\"parent\": \"B9\"", 1);
    let e = err(&t);
    assert!(
        e.contains("bad.json") && e.contains("joints[2].parent") && e.contains("B9"),
        "{e}"
    );
    assert!(e.contains("line"), "{e}");
}

#[test]
fn duplicate_names_are_rejected() {
    let t = example_text().replacen("\"name\": \"B2\"", "\"name\": \"B1\"", 1);
    assert!(err(&t).contains("duplicate body name"));
    let t = example_text().replacen("\"name\": \"J3\"", "\"name\": \"J2\"", 1);
    assert!(err(&t).contains("duplicate joint name"));
}

#[test]
fn degenerate_axis_and_bad_vectors_are_rejected() {
    let t = example_text().replacen("\"vector\": \"u\"", "\"vector\": \"w\"", 1);
    assert!(err(&t).contains("joints[0].axis.vector"));
    let t = example_text().replacen("\"u\": [0.0, 0.0, 1.0]", "\"u\": [0.0, 0.0, 2.0]", 1);
    assert!(err(&t).contains("unit vector"));
}

#[test]
fn a_body_with_too_few_markers_is_rejected() {
    let mut v: serde_json::Value = serde_json::from_str(&example_text()).expect("json");
    let markers = v["markers"].as_array_mut().expect("markers");
    markers.retain(|m| m["name"] != "B3_U" && m["name"] != "B3_V");
    let e = err(&v.to_string());
    assert!(e.contains("body B3 has 2 placed marker(s)"), "{e}");
}

#[test]
fn unknown_fields_and_missing_files_are_errors() {
    let t = example_text().replacen("\"gravity\"", "\"gravty\"", 1);
    assert!(err(&t).contains("unknown field"));
    let e = Model::from_file("/nonexistent/model.json")
        .expect_err("error")
        .to_string();
    assert!(e.contains("/nonexistent/model.json"), "{e}");
}
