//! A render of a pass range, as it lies on disk: the linear EXR and its
//! record `X.exr.json`, which says what was rendered — the pass range, and
//! fingerprints of the scene's files and of every setting — so that
//! `merge` can refuse pieces of different renders and a re-submitted job
//! can skip a piece that is already there (`render --skip-existing`).

use anyhow::{Context, Result, bail};
use photonmap::RenderSettings;
use photonmap::scene::{Camera, EnvironmentChoice};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use xxhash_rust::xxh3::Xxh3;

/// Names the record layout; records of another layout are refused.
pub const FORMAT: &str = "photonmap pass range 1";

/// What one piece of a render holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartRecord {
    pub format: String,
    /// Passes `pass_range.0..pass_range.1` (the path tracer's are samples).
    pub pass_range: (u64, u64),
    pub passes: u64,
    pub seed: u64,
    pub method: String,
    /// The scene as it was given on the command line (for messages).
    pub scene: String,
    /// xxh3 of the scene file, the files it references and the environment map.
    pub scene_hash: String,
    /// xxh3 of [`settings_text`].
    pub settings_hash: String,
    /// Every setting but the seed and the pass range, and the camera.
    pub settings: String,
    /// xxh3 of the `render` flags that wrote the piece, as parsed (less
    /// those that cannot change a pixel): `--skip-existing` skips a piece
    /// these very flags wrote over files of the same content without
    /// loading the scene. `None` in a merged record and in older ones.
    #[serde(default)]
    pub flags_hash: Option<String>,
}

impl PartRecord {
    /// Why `other` is not a piece of the render `self` belongs to, in
    /// words; `None` when both are pieces of one render (they may differ in
    /// their pass ranges only).
    pub fn difference(&self, other: &PartRecord) -> Option<String> {
        Some(if self.format != other.format {
            format!("record format {:?}, not {:?}", other.format, self.format)
        } else if self.scene_hash != other.scene_hash {
            format!(
                "scene {} (content {}), not {} (content {})",
                other.scene, other.scene_hash, self.scene, self.scene_hash
            )
        } else if self.method != other.method {
            format!("method {}, not {}", other.method, self.method)
        } else if self.seed != other.seed {
            format!("seed {}, not {}", other.seed, self.seed)
        } else if self.settings_hash != other.settings_hash {
            format!(
                "other settings ({}: {}; {}: {})",
                other.settings_hash, other.settings, self.settings_hash, self.settings
            )
        } else {
            return None;
        })
    }
}

/// The record of the render `settings` describes through `camera`.
pub fn record(
    (scene, scene_hash): (&str, &str),
    flags_hash: &str,
    settings: &RenderSettings,
    camera: &Camera,
) -> PartRecord {
    let first = settings.first_pass as u64;
    let passes = match settings.budget {
        photonmap::Budget::Samples(n) => n,
        _ => 0,
    };
    let text = settings_text(settings, camera);
    PartRecord {
        format: FORMAT.into(),
        pass_range: (first, first + passes),
        passes,
        seed: settings.seed,
        method: format!("{:?}", settings.method),
        scene: scene.into(),
        scene_hash: scene_hash.into(),
        settings_hash: hash_text(&text),
        settings: text,
        flags_hash: Some(flags_hash.into()),
    }
}

/// xxh3 of `text`, in hex.
pub fn hash_text(text: &str) -> String {
    hex(xxhash_rust::xxh3::xxh3_64(text.as_bytes()))
}

/// Every setting a piece's pixels depend on except the seed and the pass
/// range, with the camera, and the renderer's version (another version may
/// render differently).
pub fn settings_text(settings: &RenderSettings, camera: &Camera) -> String {
    let s = RenderSettings {
        budget: photonmap::Budget::Samples(0),
        first_pass: 0,
        seed: 0,
        ..settings.clone()
    };
    format!("photonmap {} {s:?} {camera:?}", env!("CARGO_PKG_VERSION"))
}

fn hex(h: u64) -> String {
    format!("{h:016x}")
}

/// The record's path beside `image`.
pub fn record_path(image: &Path) -> PathBuf {
    let mut s = image.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// Reads `image`'s record.
pub fn read_record(image: &Path) -> Result<PartRecord> {
    let p = record_path(image);
    let text = std::fs::read_to_string(&p).with_context(|| {
        format!(
            "{}: no pass-range record {} (render with --pass-range)",
            image.display(),
            p.display()
        )
    })?;
    let r: PartRecord = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a pass-range record of this photonmap", p.display()))?;
    if r.format != FORMAT {
        bail!(
            "{}: record format {:?}, this photonmap writes {FORMAT:?}",
            p.display(),
            r.format
        );
    }
    if r.pass_range.1 < r.pass_range.0 || r.passes != r.pass_range.1 - r.pass_range.0 {
        bail!("{}: pass range and pass count disagree", p.display());
    }
    Ok(r)
}

/// Writes `image` and then its record, each atomically (`image_io`), so a
/// piece killed midway never looks finished: a record is there only
/// beside the image it describes.
pub fn write_part(path: &Path, image: &photonmap::Image, record: &PartRecord) -> Result<()> {
    let rec = record_path(path);
    match std::fs::remove_file(&rec) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(e).with_context(|| format!("removing the old record {}", rec.display()));
        }
        _ => {}
    }
    photonmap::image_io::write_image(path, image, 0.0).context("writing the image")?;
    photonmap::image_io::write_file_atomically(&rec, serde_json::to_string_pretty(record)?.as_bytes())
        .context("writing the pass-range record")
}

/// True when `path` already holds the piece `expected` describes: its
/// record matches and its image reads. A piece of another render, or a
/// broken one, is rendered again.
pub fn already_rendered(path: &Path, expected: &PartRecord, size: (u32, u32)) -> Result<bool, String> {
    let Ok(found) = read_record(path) else {
        return Ok(false);
    };
    if let Some(why) = expected.difference(&found) {
        return Err(format!("{} holds another render ({why})", path.display()));
    }
    if found.pass_range != expected.pass_range {
        return Err(format!(
            "{} holds passes {}..{}, not {}..{}",
            path.display(),
            found.pass_range.0,
            found.pass_range.1,
            expected.pass_range.0,
            expected.pass_range.1
        ));
    }
    match photonmap::image_io::read_image(path) {
        Ok(img) if (img.width, img.height) == size => Ok(true),
        Ok(img) => Err(format!(
            "{} is {}x{}, not {}x{}",
            path.display(),
            img.width,
            img.height,
            size.0,
            size.1
        )),
        Err(e) => Err(format!("{} does not read ({e})", path.display())),
    }
}

/// True when `path` holds passes `range` written by the flags of
/// fingerprint `flags_hash` over scene content `scene_hash`, and its image
/// reads: the same flags over the same files make the same settings, so
/// the piece is this one without the scene being loaded to check. False
/// for anything else — the full check ([`already_rendered`], after the
/// load) decides then, as other flags can make the same settings.
pub fn written_by(path: &Path, flags_hash: &str, scene_hash: &str, range: (u64, u64)) -> bool {
    let Ok(found) = read_record(path) else {
        return false;
    };
    found.flags_hash.as_deref() == Some(flags_hash)
        && found.scene_hash == scene_hash
        && found.pass_range == range
        && photonmap::image_io::read_image(path).is_ok()
}

/// A fingerprint of the scene's content: the bytes of the glTF file, of
/// every buffer and image it references by URI, and of the environment
/// map (with its strength and rotation). Two nodes reading the same files agree on it; a file changed
/// between two submissions does not.
pub fn scene_hash(scene: Option<&Path>, env: &super::EnvArgs) -> Result<String> {
    let mut h = Xxh3::new();
    match scene {
        None => h.update(b"embedded default scene"),
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
            h.update(&bytes);
            let dir = p.parent().unwrap_or(Path::new("."));
            for uri in referenced_uris(&bytes) {
                let file = dir.join(&uri);
                let data = std::fs::read(&file)
                    .with_context(|| format!("{}: reading the file it references, {}", p.display(), file.display()))?;
                h.update(uri.as_bytes());
                h.update(&data);
            }
        }
    }
    match env.choice() {
        EnvironmentChoice::Automatic => h.update(b"automatic environment"),
        EnvironmentChoice::Off => h.update(b"no environment"),
        EnvironmentChoice::Map {
            path,
            strength,
            rotation_deg,
        } => {
            h.update(&std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?);
            h.update(&strength.to_le_bytes());
            h.update(&rotation_deg.to_le_bytes());
        }
        EnvironmentChoice::Sky(sky) => {
            h.update(b"sky");
            for v in [sky.sun_elevation_deg, sky.sun_azimuth_deg, sky.turbidity] {
                h.update(&v.to_le_bytes());
            }
        }
    }
    Ok(hex(h.digest()))
}

/// The external files (buffers, images) a .gltf or .glb names, decoded.
fn referenced_uris(file: &[u8]) -> Vec<String> {
    let json = glb_json(file).unwrap_or(file);
    let Ok(doc) = serde_json::from_slice::<serde_json::Value>(json) else {
        return Vec::new();
    };
    ["buffers", "images"]
        .iter()
        .filter_map(|k| doc[k].as_array())
        .flatten()
        .filter_map(|item| item["uri"].as_str())
        .filter(|uri| !uri.starts_with("data:"))
        .map(|uri| {
            percent_encoding::percent_decode_str(uri)
                .decode_utf8_lossy()
                .into_owned()
        })
        .collect()
}

/// The JSON chunk of a binary glTF (`glTF`, version, length, then the
/// chunk's length and type `JSON`).
fn glb_json(file: &[u8]) -> Option<&[u8]> {
    if file.get(0..4)? != b"glTF" || file.get(16..20)? != b"JSON" {
        return None;
    }
    let len = u32::from_le_bytes(file.get(12..16)?.try_into().ok()?) as usize;
    file.get(20..20 + len)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gltf_names_its_buffers_and_images_but_not_embedded_data() {
        let json = br#"{"buffers":[{"uri":"mesh%20a.bin"},{"uri":"data:application/octet-stream;base64,AAAA"}],
                       "images":[{"uri":"tex/wood.png"},{"bufferView":0}]}"#;
        assert_eq!(referenced_uris(json), ["mesh a.bin", "tex/wood.png"]);
        let mut glb = b"glTF\x02\0\0\0\0\0\0\0".to_vec();
        let chunk = br#"{"images":[{"uri":"x.png"}]}"#;
        glb.extend((chunk.len() as u32).to_le_bytes());
        glb.extend(b"JSON");
        glb.extend(chunk);
        assert_eq!(referenced_uris(&glb), ["x.png"]);
    }

    #[test]
    fn the_scene_hash_follows_every_referenced_file() {
        let dir = tempfile::tempdir().unwrap();
        let gltf = dir.path().join("s.gltf");
        std::fs::write(&gltf, br#"{"buffers":[{"uri":"s.bin"}]}"#).unwrap();
        std::fs::write(dir.path().join("s.bin"), b"one").unwrap();
        let before = scene_hash(Some(&gltf), &Default::default()).unwrap();
        assert_eq!(before, scene_hash(Some(&gltf), &Default::default()).unwrap());
        std::fs::write(dir.path().join("s.bin"), b"two").unwrap();
        assert_ne!(before, scene_hash(Some(&gltf), &Default::default()).unwrap());
        std::fs::remove_file(dir.path().join("s.bin")).unwrap();
        let e = scene_hash(Some(&gltf), &Default::default()).unwrap_err();
        assert!(format!("{e:#}").contains("s.bin"), "{e:#}");
    }

    #[test]
    fn pieces_differ_only_in_their_ranges() {
        let scene = photonmap::Scene::build(photonmap::scene::default_scene::description());
        let s = RenderSettings::for_scene(&scene, photonmap::Method::PhotonMapper);
        let a = record(("x", "h"), "f", &s, &scene.camera);
        // Pieces of one render come from other flags (their ranges).
        let b = record(
            ("x", "h"),
            "f2",
            &RenderSettings {
                first_pass: 8,
                ..s.clone()
            },
            &scene.camera,
        );
        assert_eq!(a.difference(&b), None);
        assert_eq!((b.pass_range, b.passes), ((8, 72), 64));
        let mut other = s.clone();
        other.photon_mapper.gather_rays += 1;
        let c = record(("x", "h"), "f", &other, &scene.camera);
        assert!(a.difference(&c).unwrap().contains("other settings"));
        let d = record(("y", "h2"), "f", &s, &scene.camera);
        assert!(a.difference(&d).unwrap().contains("scene y"));
    }

    #[test]
    fn a_written_piece_is_found_again_and_a_broken_one_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("part.exr");
        let scene = photonmap::Scene::build(photonmap::scene::default_scene::description());
        let s = RenderSettings::for_scene(&scene, photonmap::Method::PathTracer);
        let rec = record(("x", "h"), "f", &s, &scene.camera);
        let img = photonmap::Image {
            width: 2,
            height: 1,
            pixels: vec![photonmap::glam::Vec3::ONE; 2],
        };
        assert_eq!(already_rendered(&p, &rec, (2, 1)), Ok(false));
        write_part(&p, &img, &rec).unwrap();
        assert_eq!(read_record(&p).unwrap(), rec);
        assert_eq!(already_rendered(&p, &rec, (2, 1)), Ok(true));
        assert!(already_rendered(&p, &rec, (3, 1)).is_err());
        let range = rec.pass_range;
        assert!(
            written_by(&p, "f", "h", range),
            "the flags, files and range it was written for"
        );
        assert!(!written_by(&p, "g", "h", range), "other flags");
        assert!(!written_by(&p, "f", "h2", range), "other files");
        assert!(!written_by(&p, "f", "h", (range.0 + 1, range.1 + 1)), "another range");
        let later = record(
            ("x", "h"),
            "f",
            &RenderSettings {
                first_pass: 1,
                ..s.clone()
            },
            &scene.camera,
        );
        assert!(
            already_rendered(&p, &later, (2, 1))
                .unwrap_err()
                .contains("holds passes 0..64")
        );
        std::fs::write(&p, b"truncated").unwrap();
        assert!(!written_by(&p, "f", "h", range), "an image that does not read");
        assert!(
            already_rendered(&p, &rec, (2, 1))
                .unwrap_err()
                .contains("does not read")
        );
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 2, "no temporary file is left behind");
    }
}
