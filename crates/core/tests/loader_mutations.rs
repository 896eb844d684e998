//! A deterministic mutation fuzzer for the glTF loader, run in CI: every
//! truncation of the embedded GLB at a stride, random byte changes in its
//! header and JSON chunk, and hostile numbers put into the kit scenes' JSON
//! (sizes, counts, offsets, indices). The loader must answer `Ok` or a
//! `LoadError` naming the file — never panic, never allocate without bound.
//! The coverage-guided fuzzer (`fuzz/`, `scripts/fuzz.sh`) starts from the
//! seeds in `fuzz/seeds/`, which are also mutated here.

use photonmap::rng::Rng;
use photonmap::scene::{default_scene, load_gltf_slice};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

fn scenes() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes")
}

/// Loads `bytes` and builds the scene; returns whether it loaded, panicking
/// with the mutation's description if the loader panicked.
fn load(bytes: &[u8], base: Option<&Path>, what: &str) -> bool {
    let path = Path::new("mutant.glb");
    match catch_unwind(AssertUnwindSafe(|| {
        load_gltf_slice(bytes, base, path, "mutant").map(photonmap::Scene::build)
    })) {
        Ok(Ok(_)) => true,
        Ok(Err(e)) => {
            assert!(
                e.to_string().contains("mutant.glb"),
                "{what}: error does not name the file: {e}"
            );
            false
        }
        Err(_) => panic!("the loader panicked on {what}"),
    }
}

#[test]
fn truncated_glbs_are_errors() {
    let glb = default_scene::GLB;
    let mut errors = 0;
    for len in (0..glb.len()).step_by(997).chain([1, 4, 11, 12, 19, 20, 27, 28]) {
        if !load(&glb[..len], None, &format!("truncation to {len} bytes")) {
            errors += 1;
        }
    }
    assert!(errors > 400, "{errors}");
}

#[test]
fn corrupted_glb_headers_and_json_never_panic() {
    let glb = default_scene::GLB;
    // The JSON chunk: its length is the u32 at byte 12.
    let json_end = 20 + u32::from_le_bytes(glb[12..16].try_into().expect("4 bytes")) as usize;
    let mut rng = Rng::for_key(0xf022, 0, 0);
    let mut loaded = 0;
    for case in 0..1500 {
        let mut m = glb.to_vec();
        let edits = 1 + (rng.uniform() * 4.0) as usize;
        for _ in 0..edits {
            let at = (rng.uniform() * json_end as f32) as usize % json_end;
            m[at] = match case % 3 {
                0 => (rng.uniform() * 256.0) as u8,
                1 => m[at] ^ (1 << ((rng.uniform() * 8.0) as u32 % 8)),
                _ => b"0123456789-e.,:{}[]\"ffff"[(rng.uniform() * 24.0) as usize % 24],
            };
        }
        if load(&m, None, &format!("mutation case {case}")) {
            loaded += 1;
        }
    }
    eprintln!("{loaded} of 1500 corrupted GLBs still loaded (harmless edits), the rest were errors");
}

#[test]
fn hostile_numbers_in_gltf_json_are_errors_or_harmless() {
    let hostile = [
        "0",
        "-1",
        "4294967295",
        "4294967296",
        "1e30",
        "1e15",
        "-0.0",
        "99999999999999999999",
        "0.5",
    ];
    let mut cases = 0;
    for name in ["cornell-glass.gltf", "point-caustic.gltf"] {
        let text = std::fs::read_to_string(scenes().join(name)).expect("kit scene");
        // Every number after one of these keys, replaced by each hostile value.
        for key in [
            "\"byteLength\":",
            "\"byteOffset\":",
            "\"count\":",
            "\"bufferView\":",
            "\"indices\":",
            "\"POSITION\":",
            "\"material\":",
            "\"mesh\":",
            "\"componentType\":",
            "\"camera\":",
        ] {
            for (pos, _) in text.match_indices(key).take(3) {
                let start = pos + key.len();
                let rest = &text[start..];
                let skip = rest.len() - rest.trim_start().len();
                let num_len = rest[skip..]
                    .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
                    .unwrap_or(0);
                for h in hostile {
                    let mutated = format!("{}{}{}", &text[..start + skip], h, &text[start + skip + num_len..]);
                    load(
                        mutated.as_bytes(),
                        Some(&scenes()),
                        &format!("{name}: {key} {h} at {pos}"),
                    );
                    cases += 1;
                }
            }
        }
    }
    assert!(cases > 200, "{cases}");
}

fn files_in(sub: &str) -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz").join(sub);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .expect("fuzz directory")
        .map(|e| e.expect("dir entry").path())
        .map(|p| (p.display().to_string(), std::fs::read(&p).expect("seed")))
        .collect();
    out.sort();
    out
}

#[test]
fn fuzz_seeds_load_and_their_mutants_never_panic() {
    let seeds = files_in("seeds");
    assert!(seeds.len() >= 3);
    let mut rng = Rng::for_key(0x5eed5, 0, 0);
    for (name, bytes) in &seeds {
        assert!(load(bytes, None, name), "seed {name} should load");
        for case in 0..400 {
            let mut m = bytes.clone();
            for _ in 0..1 + case % 3 {
                let at = (rng.uniform() * m.len() as f32) as usize % m.len();
                m[at] = (rng.uniform() * 256.0) as u8;
            }
            load(&m, None, &format!("{name} mutant {case}"));
        }
        for len in 0..bytes.len() {
            load(&bytes[..len], None, &format!("{name} truncated to {len}"));
        }
    }
}

/// Inputs the cargo-fuzz target found crashing (kept in `fuzz/regressions/`):
/// each is now a clear error.
#[test]
fn fuzz_regressions_are_errors() {
    let found = files_in("regressions");
    assert!(!found.is_empty());
    for (name, bytes) in &found {
        assert!(!load(bytes, None, name), "{name} should be rejected");
    }
}
