//! write_atomic and the input guard.

use formats::{ensure_not_input, write_atomic, write_atomic_guarded, FormatError};

#[test]
fn failed_write_leaves_the_target_untouched_and_no_temp_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.txt");
    std::fs::write(&p, "old").unwrap();
    let r = write_atomic(&p, |w| {
        w.write_all(b"partial").unwrap();
        Err(FormatError::Invalid {
            file: "x".into(),
            message: "stop".into(),
        })
    });
    assert!(r.is_err());
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    write_atomic(&p, |w| {
        w.write_all(b"new").map_err(|e| FormatError::Io {
            path: "x".into(),
            action: "write",
            source: e,
        })
    })
    .unwrap();
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
}

#[test]
fn guard_refuses_an_input_even_through_dot_dot() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("a");
    std::fs::create_dir(&sub).unwrap();
    let input = sub.join("in.trc");
    std::fs::write(&input, "x").unwrap();
    let same = sub.join("..").join("a").join("in.trc");
    assert!(matches!(
        ensure_not_input(&same, &[&input]),
        Err(FormatError::WouldOverwriteInput { .. })
    ));
    let r = write_atomic_guarded(&same, &[&input], |_| Ok(()));
    assert!(r.is_err());
    assert_eq!(std::fs::read_to_string(&input).unwrap(), "x");
    assert!(ensure_not_input(&sub.join("other.trc"), &[&input]).is_ok());
}
