//! Outputs written atomically get ordinary permissions, not the temporary file's 0600.

#[cfg(unix)]
#[test]
fn outputs_are_readable_by_others() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("out.csv");
    let table = formats::Table::new(vec!["time".into()], vec![vec![0.0]]).expect("table");
    formats::csv::write(&p, &table).expect("write");
    let mode = std::fs::metadata(&p).expect("meta").permissions().mode() & 0o777;
    assert_eq!(mode, 0o644);
}
