//! Hostile input: whatever the bytes, the parser answers with an error naming file, line
//! and column (or a file-level error), and never panics.

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use turboray::format::{load, load_str, parse_bytes, parse_str};

fn scenes() -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ray"))
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    v.sort();
    v
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("turboray-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn every_truncation_is_refused_with_a_position() {
    for (path, bytes) in scenes() {
        let step = (bytes.len() / 40).max(1);
        for cut in (0..bytes.len() - 1).step_by(step) {
            let r = parse_bytes(&path, bytes[..cut].to_vec());
            let e = r.expect_err("a truncated scene must be refused");
            assert!(e.line_col().is_some(), "{e}");
        }
    }
}

#[test]
fn deep_nesting_and_entities_are_refused() {
    let deep = "<a>".repeat(100_000);
    let e = parse_str(Path::new("d.ray"), &deep).unwrap_err();
    assert!(e.message().contains("deeper"), "{e}");
    let laughs = r#"<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]><TurboRAY>&lol2;</TurboRAY>"#;
    let e = parse_str(Path::new("l.ray"), laughs).unwrap_err();
    assert!(e.message().contains("DOCTYPE"), "{e}");
    let e = parse_str(Path::new("e.ray"), "<TurboRAY>&lol;</TurboRAY>").unwrap_err();
    assert!(e.line_col().is_some());
    let e = parse_str(Path::new("c.ray"), "<TurboRAY><![CDATA[x]]></TurboRAY>").unwrap_err();
    assert!(e.message().contains("unexpected"));
}

#[test]
fn fuzzer_findings_stay_fixed() {
    // A byte-order mark followed by form feeds: quick-xml reported a position inside the
    // BOM and slicing there panicked (cargo fuzz, parse_ray).
    let e = parse_bytes(Path::new("bom.ray"), vec![0xef, 0xbb, 0xbf, 0x0c, 0x0c]).unwrap_err();
    assert!(e.line_col().is_some());
    let mut with_bom = vec![0xef, 0xbb, 0xbf];
    with_bom.extend_from_slice(
        br#"<TurboRAY><Materials/><Scene/><Render width="2" height="2"/></TurboRAY>"#,
    );
    assert!(parse_bytes(Path::new("bom.ray"), with_bom).is_ok());
}

#[test]
fn huge_files_are_refused_before_reading() {
    let p = tmp("huge.ray");
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(turboray::format::MAX_FILE_BYTES + 1).unwrap();
    let e = load(&p).unwrap_err();
    assert!(e.message().contains("limit"), "{e}");
    let _ = std::fs::remove_file(&p);
}

fn with_model(obj: &str) -> String {
    let p = tmp("m.obj");
    std::fs::write(&p, obj).unwrap();
    format!(
        r#"<TurboRAY><Materials><Material name="m"/></Materials><Scene><Model file="{}" material="m"/></Scene><Render width="4" height="4"/></TurboRAY>"#,
        p.display()
    )
}

#[test]
fn broken_obj_files_are_refused() {
    for (obj, needle) in [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n", "out of"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -10 -11 -12\n", ""),
        ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", ""),
        ("v 0 0 0\nv 1 0\nf 1 2 3\n", ""),
        ("f 1 2 3\n", ""),
        ("v 1e999 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", ""),
        ("\u{0}\u{1}\u{2}garbage", ""),
    ] {
        match load_str(&tmp("s.ray"), &with_model(obj)) {
            Err(e) => {
                assert!(e.line_col().is_some(), "{e}");
                assert!(
                    matches!(e.kind(), turboray::format::ErrorKind::Model { reason, .. } if reason.contains(needle)),
                    "{e}"
                );
            }
            // tobj may accept some of these as an empty or partial mesh: then it must be
            // a finite, in-range mesh that renders.
            Ok(d) => {
                let (_, out) = {
                    let scene = turboray::render::RenderScene::build(&d, &Default::default());
                    let out = turboray::render::Renderer::new(0)
                        .and_then(|r| r.render_scene(&scene, &Default::default()))
                        .unwrap();
                    (scene, out)
                };
                assert!(
                    out.film.pixels.iter().all(|p| p.mean.is_finite()),
                    "{obj:?}"
                );
            }
        }
    }
    // A good OBJ with relative (negative) indices loads.
    let d = load_str(
        &tmp("s.ray"),
        &with_model("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n"),
    )
    .unwrap();
    assert_eq!(d.shapes.len(), 1);
    assert!(d.assets_loaded());
}

/// A byte-level mutation: (position fraction, operation, byte).
fn mutate(mut bytes: Vec<u8>, edits: &[(f64, u8, u8)]) -> Vec<u8> {
    for &(at, op, b) in edits {
        if bytes.is_empty() {
            bytes.push(b);
            continue;
        }
        let i = ((at * bytes.len() as f64) as usize).min(bytes.len() - 1);
        match op % 4 {
            0 => {
                bytes.remove(i);
            }
            1 => bytes.insert(i, b),
            2 => bytes[i] = b,
            _ => {
                // Duplicate a slice: grows documents and repeats elements.
                let end = (i + 40).min(bytes.len());
                let dup: Vec<u8> = bytes[i..end].to_vec();
                bytes.splice(i..i, dup);
            }
        }
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]
    #[test]
    fn mutated_scenes_never_panic(which in 0usize..64, edits in prop::collection::vec((0.0f64..1.0, any::<u8>(), prop::sample::select(b"<>/=\"' -.e0123456789abcxyzSR&;\xff\n".to_vec())), 1..12)) {
        let all = scenes();
        let (path, bytes) = &all[which % all.len()];
        let m = mutate(bytes.clone(), &edits);
        match parse_bytes(path, m) {
            Ok(_) => {}
            Err(e) => prop_assert!(e.line_col().is_some() || e.message().contains("model") || e.message().contains("texture")),
        }
    }
}

#[test]
fn a_file_changing_while_read_gives_a_scene_or_an_error() {
    // The file is read in one go and parsed from memory: a writer racing the reader can
    // make it see old, new or cut-off text, and each is a scene or a clean error.
    let p = tmp("racing.ray");
    let good =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sharp-shadows.ray"))
            .unwrap();
    std::fs::write(&p, &good).unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let writer = {
        let (p, good, stop) = (p.clone(), good.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut k = 0usize;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let cut = (k * 97) % good.len();
                let _ = std::fs::write(&p, &good[..cut]);
                let _ = std::fs::write(&p, &good);
                k += 1;
            }
        })
    };
    let (mut ok, mut err) = (0, 0);
    for _ in 0..300 {
        match load(&p) {
            Ok(_) => ok += 1,
            Err(e) => {
                assert!(
                    e.line_col().is_some() || e.message().contains("cannot read"),
                    "{e}"
                );
                err += 1;
            }
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    writer.join().unwrap();
    eprintln!("racing reads: {ok} parsed, {err} refused");
}
