//! glTF 2.0 loading (`.gltf` with external or embedded buffers, `.glb`).
//! The only module that sees `gltf` types: it turns a file into a plain
//! [`SceneDescription`], following the conventions of the scene kit
//! (`tests/scenes/README.md`).

use super::LoadError;
use super::attributes;
use super::{Camera, Filter, MeshDesc, MeshInstance, Mipmaps, PunctualLight, SceneDescription, Texture, WrapMode};
use crate::Rgb;
use crate::geometry::Placement;
use crate::material::{AlphaMode, Material, TextureRef, UvTransform, absorption_coefficient};
use crate::progress::{LoadProgress, LoadStage};
use glam::{Mat4, Vec2, Vec3, Vec4};
use gltf::khr_lights_punctual::Kind as LightKind;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Extensions whose meaning we implement (a file may require these).
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_materials_emissive_strength",
    // Glass is a closed solid; its attenuation is Beer–Lambert absorption
    // inside it (`Scene::volume_transmittance`).
    "KHR_materials_volume",
    "KHR_texture_transform",
    // 8- and 16-bit vertex attributes (`attributes::read`).
    "KHR_mesh_quantization",
    // Converted to metallic-roughness (`Loader::specular_glossiness`).
    "KHR_materials_pbrSpecularGlossiness",
    // `Material::unlit`.
    "KHR_materials_unlit",
];

/// The IOR a specular-glossiness material's converted specular layer
/// gets: `((η−1)/(η+1))²` is then 0.996, so its F0 is the file's specular
/// colour (scaled back by that factor) rather than 4 % of it.
const SPECULAR_GLOSSINESS_IOR: f32 = 1000.0;

/// Deepest node hierarchy followed (guards against cyclic `children`).
const MAX_NODE_DEPTH: usize = 256;

/// A primitive placed by several nodes is stored once and instanced
/// (`SceneDescription::meshes`) from this many triangles up; smaller ones
/// are copied per node: a copy then costs less than a placement (about 170
/// bytes of transform and tree) and traces faster than a second level.
/// (`Scene::build` copies emissive ones per placement.)
pub const MIN_INSTANCED_TRIANGLES: usize = 64;

/// Loads a glTF or GLB file.
pub fn load_gltf(path: &Path) -> Result<SceneDescription, LoadError> {
    load_gltf_with_progress(path, &LoadProgress::new())
}

/// [`load_gltf`], reporting to `progress` as it goes (a viewer's bar).
pub fn load_gltf_with_progress(path: &Path, progress: &LoadProgress) -> Result<SceneDescription, LoadError> {
    progress.set(LoadStage::Reading, 0, 1);
    let bytes = std::fs::read(path).map_err(|reason| LoadError::Io {
        path: path.to_path_buf(),
        reason,
    })?;
    let base = path
        .parent()
        .map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p });
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    load_slice(&bytes, (base, path, &name), progress)
}

/// Loads from bytes. External URIs resolve against `base` (none: only
/// embedded data is allowed). `path` names the source in errors.
pub fn load_gltf_slice(
    bytes: &[u8],
    base: Option<&Path>,
    path: &Path,
    name: &str,
) -> Result<SceneDescription, LoadError> {
    load_slice(bytes, (base, path, name), &LoadProgress::new())
}

/// [`load_gltf_slice`] reporting to `progress`.
fn load_slice(
    bytes: &[u8],
    (base, path, name): (Option<&Path>, &Path, &str),
    progress: &LoadProgress,
) -> Result<SceneDescription, LoadError> {
    let (invalid, parse_err) = (invalid_in(path), parse_error_in(path));
    check_glb_header(bytes).map_err(invalid)?;
    let parsed = std::panic::catch_unwind(|| gltf::Gltf::from_slice_without_validation(bytes)).map_err(|_| {
        invalid("malformed glTF that the parser could not report properly (it panicked; please report the file)".into())
    })?;
    let gltf::Gltf { document, blob } = parsed.map_err(parse_err)?;
    let mut root = document.into_json();
    let unsupported: Vec<&str> = root
        .extensions_required
        .iter()
        .map(String::as_str)
        .filter(|e| !SUPPORTED_EXTENSIONS.contains(e))
        .collect();
    if !unsupported.is_empty() {
        return Err(LoadError::UnsupportedExtension {
            path: path.to_path_buf(),
            names: unsupported.join(", "),
        });
    }
    let mut warnings = Vec::new();
    for e in &root.extensions_used {
        if !SUPPORTED_EXTENSIONS.contains(&e.as_str()) {
            warnings.push(format!("ignoring optional glTF extension {e}"));
        }
    }
    // Required extensions are checked above against our own list (which is
    // wider than the gltf crate's); validate everything else.
    root.extensions_required.clear();
    precheck(&root).map_err(invalid)?;
    // The gltf crate panics on some malformed files its validation misses
    // (found by tests/loader_mutations.rs); `precheck` rejects the known
    // ones, and this turns any other into an error instead of a crash.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        load_document(root, blob, (base, path, name), warnings, progress)
    }))
    .unwrap_or_else(|_| {
        Err(invalid(
            "malformed glTF that the parser could not report properly (it panicked; please report the file)".into(),
        ))
    })
}

/// `LoadError::Invalid` for `path`, from a reason.
fn invalid_in(path: &Path) -> impl Fn(String) -> LoadError + Copy + '_ {
    move |reason| LoadError::Invalid {
        path: path.to_path_buf(),
        reason,
    }
}

/// `LoadError::Parse` for `path`, from the gltf crate's error.
fn parse_error_in(path: &Path) -> impl Fn(gltf::Error) -> LoadError + Copy + '_ {
    move |e| LoadError::Parse {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// The GLB header's declared length must cover the header itself: the gltf
/// crate subtracts 12 from it unchecked (an overflow panic in debug builds;
/// found by the cargo-fuzz target).
fn check_glb_header(bytes: &[u8]) -> Result<(), String> {
    if bytes.len() >= 4 && &bytes[..4] == b"glTF" {
        let Some(len) = bytes.get(8..12) else {
            return Err(format!(
                "GLB file of {} bytes is shorter than its 12-byte header",
                bytes.len()
            ));
        };
        let declared = u32::from_le_bytes([len[0], len[1], len[2], len[3]]);
        if declared < 12 {
            return Err(format!(
                "GLB header declares a total length of {declared} bytes, less than the header"
            ));
        }
    }
    Ok(())
}

/// Index and count checks the gltf crate's validation relies on without
/// checking them itself (it indexes with them).
fn precheck(root: &gltf::json::Root) -> Result<(), String> {
    check_version(&root.asset.version, root.asset.min_version.as_deref())?;
    precheck_accessors(root)?;
    precheck_buffer_views(root)?;
    precheck_images(root)?;
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            precheck_primitive(root, prim).map_err(|e| format!("mesh {m} primitive {p}{e}"))?;
        }
    }
    Ok(())
}

/// The glTF version this loader reads.
const GLTF_VERSION: (u32, u32) = (2, 0);

/// `asset.version` must be 2.x (a major version is a breaking change; a
/// newer minor version is readable by design), and `asset.minVersion`, when
/// given, must not be above the 2.0 we implement.
fn check_version(version: &str, min_version: Option<&str>) -> Result<(), String> {
    let parse = |v: &str| -> Option<(u32, u32)> {
        let (major, minor) = v.split_once('.')?;
        Some((major.parse().ok()?, minor.parse().ok()?))
    };
    let v = parse(version).ok_or_else(|| format!("asset.version {version:?} is not of the form MAJOR.MINOR"))?;
    if v.0 != GLTF_VERSION.0 {
        return Err(format!(
            "asset.version is {version}, but this loader reads glTF {}.x",
            GLTF_VERSION.0
        ));
    }
    if let Some(min) = min_version {
        let m = parse(min).ok_or_else(|| format!("asset.minVersion {min:?} is not of the form MAJOR.MINOR"))?;
        if m > GLTF_VERSION {
            return Err(format!(
                "asset.minVersion is {min}: the file needs a newer glTF than the {}.{} this loader reads",
                GLTF_VERSION.0, GLTF_VERSION.1
            ));
        }
    }
    Ok(())
}

fn precheck_accessors(root: &gltf::json::Root) -> Result<(), String> {
    for (i, a) in root.accessors.iter().enumerate() {
        if a.count.0 == 0 {
            return Err(format!("accessor {i} has count 0 (glTF requires at least 1)"));
        }
        if a.count.0 > 1 << 32 {
            return Err(format!(
                "accessor {i} declares {} elements, more than any buffer can hold",
                a.count.0
            ));
        }
    }
    Ok(())
}

fn precheck_buffer_views(root: &gltf::json::Root) -> Result<(), String> {
    for (i, v) in root.buffer_views.iter().enumerate() {
        let Some(buffer) = root.buffers.get(v.buffer.value()) else {
            return Err(format!(
                "buffer view {i} refers to buffer {}, which does not exist",
                v.buffer.value()
            ));
        };
        let end = v.byte_offset.map_or(0, |o| o.0).checked_add(v.byte_length.0);
        if end.is_none_or(|e| e > buffer.byte_length.0) {
            return Err(format!(
                "buffer view {i} (offset {}, length {}) runs past the end of buffer {} ({} bytes)",
                v.byte_offset.map_or(0, |o| o.0),
                v.byte_length.0,
                v.buffer.value(),
                buffer.byte_length.0
            ));
        }
    }
    Ok(())
}

fn precheck_images(root: &gltf::json::Root) -> Result<(), String> {
    for (i, img) in root.images.iter().enumerate() {
        match (&img.buffer_view, &img.uri) {
            (Some(v), _) if v.value() >= root.buffer_views.len() => {
                return Err(format!(
                    "image {i} refers to buffer view {}, which does not exist",
                    v.value()
                ));
            }
            (Some(_), _) if img.mime_type.is_none() => {
                return Err(format!("image {i} is stored in a buffer view but has no mimeType"));
            }
            (None, None) => return Err(format!("image {i} has neither a uri nor a bufferView")),
            _ => {}
        }
    }
    Ok(())
}

/// A primitive's accessor indices and layouts; the error continues
/// "mesh M primitive P".
fn precheck_primitive(root: &gltf::json::Root, prim: &gltf::json::mesh::Primitive) -> Result<(), String> {
    use gltf::json::accessor::{ComponentType as C, GenericComponentType as G, Type as T};
    use gltf::json::mesh::Semantic;
    use gltf::json::validation::Checked;
    let n_acc = root.accessors.len();
    let bad = prim
        .attributes
        .values()
        .map(|a| a.value())
        .chain(prim.indices.as_ref().map(|a| a.value()))
        .find(|&a| a >= n_acc);
    if let Some(a) = bad {
        return Err(format!(" refers to accessor {a}, but the file has {n_acc} accessor(s)"));
    }
    // The readers we use assume these layouts (debug assertions in
    // the gltf crate; garbage in release builds; found by cargo-fuzz).
    for (sem, acc) in &prim.attributes {
        let a = &root.accessors[acc.value()];
        let (ty, ct) = (&a.type_, &a.component_type);
        let ok = match sem {
            // Floats, or KHR_mesh_quantization's 8/16-bit integers.
            Checked::Valid(Semantic::Positions) => matches!(
                (ty, ct),
                (
                    Checked::Valid(T::Vec3),
                    Checked::Valid(G(C::F32 | C::I8 | C::U8 | C::I16 | C::U16))
                )
            ),
            Checked::Valid(Semantic::Normals) => matches!(
                (ty, ct),
                (Checked::Valid(T::Vec3), Checked::Valid(G(C::F32 | C::I8 | C::I16)))
            ),
            Checked::Valid(Semantic::Tangents) => matches!(
                (ty, ct),
                (Checked::Valid(T::Vec4), Checked::Valid(G(C::F32 | C::I8 | C::I16)))
            ),
            Checked::Valid(Semantic::TexCoords(_)) => matches!(
                (ty, ct),
                (
                    Checked::Valid(T::Vec2),
                    Checked::Valid(G(C::F32 | C::I8 | C::U8 | C::I16 | C::U16))
                )
            ),
            _ => true,
        };
        if !ok {
            return Err(format!(
                ": accessor {} has the wrong type or component type for its attribute",
                acc.value()
            ));
        }
    }
    if let Some(ix) = &prim.indices {
        let a = &root.accessors[ix.value()];
        let ok = matches!(a.type_, Checked::Valid(T::Scalar))
            && matches!(a.component_type, Checked::Valid(G(C::U8 | C::U16 | C::U32)));
        if !ok {
            return Err(format!(
                ": index accessor {} is not a scalar of unsigned byte, short or int",
                ix.value()
            ));
        }
    }
    Ok(())
}

fn load_document(
    root: gltf::json::Root,
    blob: Option<Vec<u8>>,
    (base, path, name): (Option<&Path>, &Path, &str),
    warnings: Vec<String>,
    progress: &LoadProgress,
) -> Result<SceneDescription, LoadError> {
    let (invalid, parse_err) = (invalid_in(path), parse_error_in(path));
    let document = gltf::Document::from_json(root).map_err(parse_err)?;

    let buffers = load_buffers(&document, base, blob, path)?;
    let mut loader = Loader {
        path: path.to_path_buf(),
        buffers: &buffers,
        desc: SceneDescription {
            name: name.to_string(),
            warnings,
            ..Default::default()
        },
        default_material: None,
        instances: 0,
        texture_map: HashMap::new(),
        roughness_from_glossiness: HashMap::new(),
        base,
        decoded: HashMap::new(),
        uses: HashMap::new(),
        shared: HashMap::new(),
        progress: (progress, 0, 0),
    };
    for m in document.materials() {
        let mat = loader.material(&m)?;
        loader.desc.materials.push(mat);
    }
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| invalid("the file has no scene".into()))?;
    loader.desc.image_size = image_size_from_extras(scene.extras());
    match environment_from_extras(scene.extras()) {
        Some(Some(radiance)) => loader.desc.environment = Some(super::Environment::uniform(radiance)),
        Some(None) => loader.desc.warnings.push(
            "scene extras: \"environment\" is not {\"uniform\": [r, g, b]} with finite non-negative values; ignored"
                .into(),
        ),
        None => {}
    }
    for node in scene.nodes() {
        count_mesh_uses(&node, 0, &mut loader.uses);
    }
    let sizes: Vec<usize> = document
        .meshes()
        .map(|m| m.primitives().map(|p| corner_count(&p)).sum())
        .collect();
    loader.progress.2 = loader
        .uses
        .iter()
        .map(|(&m, uses)| uses * sizes.get(m).unwrap_or(&0))
        .sum();
    // Shown from the first primitive on: a big one takes seconds.
    progress.set(LoadStage::Meshes, 0, loader.progress.2);
    let mut camera = None;
    for node in scene.nodes() {
        loader.node(&node, Mat4::IDENTITY, 0, &mut camera)?;
    }
    loader.desc.camera = camera;
    Ok(loader.desc)
}

fn load_buffers(
    document: &gltf::Document,
    base: Option<&Path>,
    mut blob: Option<Vec<u8>>,
    path: &Path,
) -> Result<Vec<gltf::buffer::Data>, LoadError> {
    let mut out = Vec::new();
    for buffer in document.buffers() {
        let what = match buffer.source() {
            gltf::buffer::Source::Bin => "the GLB binary chunk".to_string(),
            gltf::buffer::Source::Uri(u) if u.starts_with("data:") => "an embedded data URI".to_string(),
            gltf::buffer::Source::Uri(u) => format!("{u:?}"),
        };
        let data = gltf::buffer::Data::from_source_and_blob(buffer.source(), base, &mut blob).map_err(|e| {
            LoadError::Invalid {
                path: path.to_path_buf(),
                reason: format!("buffer {} ({what}): {e}", buffer.index()),
            }
        })?;
        if data.len() < buffer.length() {
            return Err(LoadError::Invalid {
                path: path.to_path_buf(),
                reason: format!(
                    "buffer {} ({what}) is {} bytes, shorter than the {} bytes the file declares",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                ),
            });
        }
        out.push(data);
    }
    Ok(out)
}

fn image_size_from_extras(extras: &gltf::json::Extras) -> Option<(u32, u32)> {
    let raw = extras.as_ref()?;
    let v: serde_json::Value = serde_json::from_str(raw.get()).ok()?;
    let w = v.get("image_width")?.as_u64()?;
    let h = v.get("image_height")?.as_u64()?;
    (w > 0 && h > 0 && w <= 1 << 15 && h <= 1 << 15).then_some((w as u32, h as u32))
}

/// A uniform environment the scene's `extras` ask for:
/// `"environment": {"uniform": [r, g, b]}` (linear radiance; this
/// project's convention, as `image_width`, for scenes whose sky is part of
/// the scene: `scripts/hard_indirect.py`'s sun-window). `--env` replaces it.
/// `None` without the key, `Some(None)` when it is malformed.
fn environment_from_extras(extras: &gltf::json::Extras) -> Option<Option<Rgb>> {
    let raw = extras.as_ref()?;
    let v: serde_json::Value = serde_json::from_str(raw.get()).ok()?;
    let env = v.get("environment")?;
    let c: Vec<f32> = env
        .get("uniform")
        .and_then(|c| c.as_array())
        .map(|c| c.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect())
        .unwrap_or_default();
    Some(match c[..] {
        [r, g, b] if [r, g, b].iter().all(|x| x.is_finite() && *x >= 0.0) => Some(Rgb::new(r, g, b)),
        _ => None,
    })
}

/// One primitive's vertex attributes, object space.
struct Vertices {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    uvs1: Option<Vec<Vec2>>,
    colors: Option<Vec<Vec4>>,
}

/// A `KHR_texture_transform` as read: offset, rotation, scale, UV set.
type TransformJson = ([f32; 2], f32, [f32; 2], Option<u32>);

/// What a material reads from a texture, which decides the placeholder of
/// one that cannot be read: colour shows the gap (a magenta and black
/// checker, every renderer's sign of a missing texture); a normal map is
/// flat and data (metallic-roughness) is white, so the rest of the
/// material renders as its factors say.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TextureUse {
    Colour,
    Normal,
    Data,
}

impl TextureUse {
    fn placeholder(self) -> Texture {
        match self {
            TextureUse::Colour => {
                let mut t = Texture::checker(8, [255, 0, 255, 255], [0, 0, 0, 255]);
                (t.filter, t.mipmaps) = (Filter::Nearest, Mipmaps::Off);
                t
            }
            TextureUse::Normal => Texture::new(1, 1, vec![[128, 128, 255, 255]]),
            TextureUse::Data => Texture::new(1, 1, vec![[255, 255, 255, 255]]),
        }
    }
}

struct Loader<'a> {
    /// Where to report, the primitive placements' corners (index counts)
    /// done and in all.
    progress: (&'a LoadProgress, usize, usize),
    path: PathBuf,
    buffers: &'a [gltf::buffer::Data],
    desc: SceneDescription,
    default_material: Option<u32>,
    /// Mesh primitive instances emitted so far (next instance id).
    instances: u32,
    /// glTF texture index → our texture index.
    texture_map: HashMap<usize, usize>,
    /// (our texture index, glossiness factor's bits) → the roughness
    /// texture made from that texture's glossiness.
    roughness_from_glossiness: HashMap<(usize, u32), usize>,
    base: Option<&'a Path>,
    /// Each (mesh, primitive) decoded once: a mesh under many nodes is
    /// read, checked and given tangents (MikkTSpace) once, then moved to
    /// world space per node.
    decoded: HashMap<(usize, usize), Rc<MeshDesc>>,
    /// How many nodes of the scene place each mesh.
    uses: HashMap<usize, usize>,
    /// (mesh, primitive) → its index in `desc.meshes`, once instanced.
    shared: HashMap<(usize, usize), u32>,
}

/// Counts, per mesh, the nodes under `node` that place it (to the depth
/// the loader walks; deeper hierarchies are refused there).
fn count_mesh_uses(node: &gltf::Node, depth: usize, uses: &mut HashMap<usize, usize>) {
    if depth > MAX_NODE_DEPTH {
        return;
    }
    if let Some(mesh) = node.mesh() {
        *uses.entry(mesh.index()).or_insert(0) += 1;
    }
    for child in node.children() {
        count_mesh_uses(&child, depth + 1, uses);
    }
}

impl Loader<'_> {
    fn invalid(&self, reason: String) -> LoadError {
        LoadError::Invalid {
            path: self.path.clone(),
            reason,
        }
    }

    fn material(&mut self, m: &gltf::Material) -> Result<Material, LoadError> {
        let label = m.name().map_or_else(
            || format!("material {}", m.index().unwrap_or(0)),
            |n| format!("material {n:?}"),
        );
        let pbr = m.pbr_metallic_roughness();
        let bc = pbr.base_color_factor();
        let mut mat = Material {
            name: m.name().unwrap_or("unnamed").to_string(),
            base_color: Rgb::new(bc[0], bc[1], bc[2]),
            metallic: pbr.metallic_factor(),
            roughness: pbr.roughness_factor(),
            double_sided: m.double_sided(),
            unlit: m.unlit(),
            ..Material::default()
        };
        self.base_layer(m, &mut mat, &label)?;
        if let Some((map, scale)) = self.normal_texture(m, &label)? {
            (mat.normal_texture, mat.normal_scale) = (Some(map), scale);
        }
        if let Some(t) = m.transmission() {
            mat.transmission = t.transmission_factor();
            if t.transmission_texture().is_some() {
                self.desc
                    .warnings
                    .push(format!("{label}: transmission texture ignored"));
            }
        }
        if let Some(ior) = m.ior() {
            mat.ior = if ior.is_finite() && ior >= 1.0 { ior } else { 1.5 };
        }
        if let Some(s) = m.specular() {
            mat.specular = s.specular_factor();
            let c = s.specular_color_factor();
            mat.specular_color = Rgb::new(c[0], c[1], c[2]);
            let slot = format!("{label} specularColorTexture");
            mat.specular_color_texture = self.texture_ref(s.specular_color_texture(), TextureUse::Colour, &slot)?;
            if s.specular_texture().is_some() {
                self.desc
                    .warnings
                    .push(format!("{label}: specularTexture ignored (specularFactor used)"));
            }
        }
        if let Some(v) = m.volume() {
            let c = v.attenuation_color();
            mat.absorption = absorption_coefficient(Rgb::new(c[0], c[1], c[2]), v.attenuation_distance());
            if mat.absorption.is_some() && !mat.is_transmissive() {
                self.desc
                    .warnings
                    .push(format!("{label}: volume attenuation of an opaque material ignored"));
                mat.absorption = None;
            }
        }
        let e = m.emissive_factor();
        let strength = m.emissive_strength().unwrap_or(1.0);
        mat.emission = Rgb::new(e[0], e[1], e[2]) * strength;
        if !mat.emission.is_finite() || mat.emission.min_element() < 0.0 {
            self.desc
                .warnings
                .push(format!("{label}: invalid emission {:?} set to black", mat.emission));
            mat.emission = Rgb::ZERO;
        }
        mat.emissive_texture = self.texture_ref(
            m.emissive_texture(),
            TextureUse::Colour,
            &format!("{label} emissiveTexture"),
        )?;
        if mat.transmission > 0.0 && mat.transmission < 1.0 {
            self.desc.warnings.push(format!(
                "{label}: partial transmission {} rendered as {}",
                mat.transmission,
                if mat.is_transmissive() { "clear glass" } else { "opaque" }
            ));
        }
        if mat.is_transmissive() && mat.roughness > 0.0 {
            self.desc
                .warnings
                .push(format!("{label}: rough transmission rendered as smooth glass"));
        }
        if !mat.base_color.is_finite() {
            mat.base_color = Rgb::splat(0.5);
        }
        Ok(mat)
    }

    /// The base layer's textures and coverage: metallic-roughness's, or
    /// those of a specular-glossiness material, which replaces it (a file
    /// may keep both, the former for viewers without the extension: its
    /// textures are then not read).
    fn base_layer(&mut self, m: &gltf::Material, mat: &mut Material, label: &str) -> Result<(), LoadError> {
        let pbr = m.pbr_metallic_roughness();
        let alpha = match m.pbr_specular_glossiness() {
            Some(sg) => {
                self.specular_glossiness(&sg, mat, label)?;
                sg.diffuse_factor()[3]
            }
            None => {
                mat.base_color_texture = self.texture_ref(
                    pbr.base_color_texture(),
                    TextureUse::Colour,
                    &format!("{label} baseColorTexture"),
                )?;
                mat.metallic_roughness_texture = self.texture_ref(
                    pbr.metallic_roughness_texture(),
                    TextureUse::Data,
                    &format!("{label} metallicRoughnessTexture"),
                )?;
                pbr.base_color_factor()[3]
            }
        };
        (mat.alpha, mat.alpha_mode) = self.alpha(m, alpha, label);
        Ok(())
    }

    /// `KHR_materials_pbrSpecularGlossiness` as metallic-roughness with a
    /// specular layer, the conversion the Khronos notes describe (and
    /// glTF-Transform's `metalRough` makes): base colour = diffuse,
    /// metallic 0, roughness = 1 − glossiness, and a dielectric layer whose
    /// F0 is the specular colour ([`SPECULAR_GLOSSINESS_IOR`], specular 1).
    /// The texture's specular colour (RGB) is the specular colour texture,
    /// its glossiness (alpha) becomes a roughness texture.
    fn specular_glossiness(
        &mut self,
        sg: &gltf::material::PbrSpecularGlossiness,
        mat: &mut Material,
        label: &str,
    ) -> Result<(), LoadError> {
        let d = sg.diffuse_factor();
        mat.base_color = Rgb::new(d[0], d[1], d[2]);
        let diffuse = format!("{label} diffuseTexture");
        mat.base_color_texture = self.texture_ref(sg.diffuse_texture(), TextureUse::Colour, &diffuse)?;
        let glossiness = sg.glossiness_factor().clamp(0.0, 1.0);
        (mat.metallic, mat.roughness) = (0.0, 1.0 - glossiness);
        let r = ((SPECULAR_GLOSSINESS_IOR - 1.0) / (SPECULAR_GLOSSINESS_IOR + 1.0)).powi(2);
        let s = sg.specular_factor();
        (mat.specular, mat.ior) = (1.0, SPECULAR_GLOSSINESS_IOR);
        mat.specular_color = Rgb::new(s[0], s[1], s[2]) / r;
        let slot = format!("{label} specularGlossinessTexture");
        if let Some(t) = self.texture_ref(sg.specular_glossiness_texture(), TextureUse::Data, &slot)? {
            // Colour: its RGB is sRGB-encoded, read as `lookup` reads
            // colour; its alpha is linear either way.
            mat.specular_color_texture = Some(t);
            mat.roughness = 1.0;
            mat.metallic_roughness_texture = Some(TextureRef {
                texture: self.roughness_texture(t.texture, glossiness),
                ..t
            });
        }
        Ok(())
    }

    /// Our texture holding `1 − glossiness · alpha` of texture `texture` as
    /// roughness (green; metallic, blue, 0), made once per texture and
    /// glossiness factor.
    fn roughness_texture(&mut self, texture: usize, glossiness: f32) -> usize {
        let key = (texture, glossiness.to_bits());
        if let Some(&i) = self.roughness_from_glossiness.get(&key) {
            return i;
        }
        let roughness = self.desc.textures[texture].map_texels(|t| {
            let g = glossiness * f32::from(t[3]) / 255.0;
            [0, ((1.0 - g) * 255.0).round() as u8, 0, 255]
        });
        self.desc.textures.push(roughness);
        let i = self.desc.textures.len() - 1;
        self.roughness_from_glossiness.insert(key, i);
        i
    }

    /// Coverage and `alphaMode`; a cutoff outside [0, 1] or a non-finite
    /// alpha is repaired with a warning.
    fn alpha(&mut self, m: &gltf::Material, alpha: f32, label: &str) -> (f32, AlphaMode) {
        let alpha = if alpha.is_finite() {
            alpha.clamp(0.0, 1.0)
        } else {
            self.desc
                .warnings
                .push(format!("{label}: base colour alpha {alpha} read as 1"));
            1.0
        };
        let mode = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            gltf::material::AlphaMode::Mask => {
                let c = m.alpha_cutoff().unwrap_or(0.5);
                let cutoff = if c.is_finite() { c.clamp(0.0, 1.0) } else { 0.5 };
                if cutoff != c {
                    self.desc
                        .warnings
                        .push(format!("{label}: alphaCutoff {c} outside [0, 1], using {cutoff}"));
                }
                AlphaMode::Mask { cutoff }
            }
        };
        (alpha, mode)
    }

    fn texture_ref(
        &mut self,
        info: Option<gltf::texture::Info>,
        usage: TextureUse,
        label: &str,
    ) -> Result<Option<TextureRef>, LoadError> {
        let Some(info) = info else {
            return Ok(None);
        };
        let transform = info
            .texture_transform()
            .map(|t| (t.offset(), t.rotation(), t.scale(), t.tex_coord()));
        self.texture_slot(&info.texture(), info.tex_coord(), transform, usage, label)
            .map(Some)
    }

    /// The normal map and its scale.
    fn normal_texture(&mut self, m: &gltf::Material, label: &str) -> Result<Option<(TextureRef, f32)>, LoadError> {
        let Some(n) = m.normal_texture() else {
            return Ok(None);
        };
        // The gltf crate exposes KHR_texture_transform on textureInfo only;
        // a normalTextureInfo carries it as a plain extension value.
        let transform = n.extension_value("KHR_texture_transform").map(|v| {
            let pair = |key: &str, default: f32| {
                let get = |i: usize| v[key][i].as_f64().map_or(default, |x| x as f32);
                [get(0), get(1)]
            };
            let rotation = v["rotation"].as_f64().map_or(0.0, |x| x as f32);
            let tex_coord = v["texCoord"].as_u64().map(|x| x as u32);
            (pair("offset", 0.0), rotation, pair("scale", 1.0), tex_coord)
        });
        let label = format!("{label} normalTexture");
        let slot = self.texture_slot(&n.texture(), n.tex_coord(), transform, TextureUse::Normal, &label)?;
        let scale = if n.scale().is_finite() { n.scale() } else { 1.0 };
        Ok(Some((slot, scale)))
    }

    /// A texture slot: the texture (loaded once per glTF texture), its UV
    /// set and its `KHR_texture_transform`.
    fn texture_slot(
        &mut self,
        tex: &gltf::Texture,
        tex_coord: u32,
        transform: Option<TransformJson>,
        usage: TextureUse,
        label: &str,
    ) -> Result<TextureRef, LoadError> {
        let mut tex_coord = tex_coord;
        let mut uv_transform = UvTransform::default();
        if let Some((offset, rotation, scale, set)) = transform {
            tex_coord = set.unwrap_or(tex_coord);
            uv_transform = UvTransform::new(offset, rotation, scale).unwrap_or_else(|| {
                self.desc.warnings.push(format!(
                    "{label}: KHR_texture_transform with a non-finite value ignored"
                ));
                UvTransform::default()
            });
        }
        if tex_coord > 1 {
            self.desc.warnings.push(format!(
                "{label}: texture uses TEXCOORD_{tex_coord}, only sets 0 and 1 are read (using 0)"
            ));
            tex_coord = 0;
        }
        let index = match self.texture_map.get(&tex.index()) {
            Some(&i) => i,
            None => match self.texture(tex) {
                Ok(t) => {
                    self.desc.textures.push(t);
                    let i = self.desc.textures.len() - 1;
                    self.texture_map.insert(tex.index(), i);
                    i
                }
                Err(reason) => self.placeholder(usage, format!("{label}: {reason}")),
            },
        };
        Ok(TextureRef {
            texture: index,
            tex_coord,
            transform: uv_transform,
        })
    }

    /// A texture that could not be read, replaced so the model still loads
    /// (as Blender and the web viewers load it): said in the warnings and in
    /// `missing_textures` (`--strict` refuses the file for it). Not cached:
    /// each slot gets the placeholder of its use.
    fn placeholder(&mut self, usage: TextureUse, problem: String) -> usize {
        let shown = match usage {
            TextureUse::Colour => "a magenta and black checker",
            TextureUse::Normal => "a flat normal map",
            TextureUse::Data => "white (the material's factors alone)",
        };
        self.desc
            .warnings
            .push(format!("{problem}; rendered with {shown} in its place"));
        self.desc.missing_textures.push(problem);
        self.desc.textures.push(usage.placeholder());
        self.desc.textures.len() - 1
    }

    /// The texture `tex`, or why its image cannot be used.
    fn texture(&self, tex: &gltf::Texture) -> Result<Texture, String> {
        use gltf::image::Format;
        let image = tex.source();
        let what = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                format!("image {} ({uri:?})", image.index())
            }
            _ => format!("image {}", image.index()),
        };
        let data = gltf::image::Data::from_source(image.source(), self.base, self.buffers)
            .map_err(|e| format!("{what}: {e}"))?;
        let n = (data.width as usize) * (data.height as usize);
        let px = &data.pixels;
        let get8 = |i: usize| px.get(i).copied().unwrap_or(0);
        let get16 = |i: usize| (u16::from_le_bytes([get8(2 * i), get8(2 * i + 1)]) >> 8) as u8;
        let getf = |i: usize| {
            let b = [get8(4 * i), get8(4 * i + 1), get8(4 * i + 2), get8(4 * i + 3)];
            (f32::from_le_bytes(b).clamp(0.0, 1.0) * 255.0 + 0.5) as u8
        };
        let texels: Vec<[u8; 4]> = (0..n)
            .map(|i| match data.format {
                Format::R8 => [get8(i), get8(i), get8(i), 255],
                Format::R8G8 => [get8(2 * i), get8(2 * i + 1), 0, 255],
                Format::R8G8B8 => [get8(3 * i), get8(3 * i + 1), get8(3 * i + 2), 255],
                Format::R8G8B8A8 => [get8(4 * i), get8(4 * i + 1), get8(4 * i + 2), get8(4 * i + 3)],
                Format::R16 => [get16(i), get16(i), get16(i), 255],
                Format::R16G16 => [get16(2 * i), get16(2 * i + 1), 0, 255],
                Format::R16G16B16 => [get16(3 * i), get16(3 * i + 1), get16(3 * i + 2), 255],
                Format::R16G16B16A16 => [get16(4 * i), get16(4 * i + 1), get16(4 * i + 2), get16(4 * i + 3)],
                Format::R32G32B32FLOAT => [getf(3 * i), getf(3 * i + 1), getf(3 * i + 2), 255],
                Format::R32G32B32A32FLOAT => [getf(4 * i), getf(4 * i + 1), getf(4 * i + 2), getf(4 * i + 3)],
            })
            .collect();
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::Repeat => WrapMode::Repeat,
            gltf::texture::WrappingMode::MirroredRepeat => WrapMode::MirroredRepeat,
            gltf::texture::WrappingMode::ClampToEdge => WrapMode::ClampToEdge,
        };
        let sampler = tex.sampler();
        use gltf::texture::MinFilter;
        let mut texture = Texture::new(data.width, data.height, texels);
        texture.wrap_s = wrap(sampler.wrap_s());
        texture.wrap_t = wrap(sampler.wrap_t());
        texture.filter = match sampler.mag_filter() {
            Some(gltf::texture::MagFilter::Nearest) => Filter::Nearest,
            _ => Filter::Linear,
        };
        texture.mipmaps = match sampler.min_filter() {
            Some(MinFilter::Nearest | MinFilter::Linear) => Mipmaps::Off,
            Some(MinFilter::NearestMipmapNearest | MinFilter::LinearMipmapNearest) => Mipmaps::Nearest,
            Some(MinFilter::NearestMipmapLinear | MinFilter::LinearMipmapLinear) | None => Mipmaps::Linear,
        };
        Ok(texture)
    }

    fn default_material(&mut self) -> u32 {
        *self.default_material.get_or_insert_with(|| {
            self.desc.materials.push(Material::default());
            (self.desc.materials.len() - 1) as u32
        })
    }

    fn node(
        &mut self,
        node: &gltf::Node,
        parent: Mat4,
        depth: usize,
        camera: &mut Option<Camera>,
    ) -> Result<(), LoadError> {
        if depth > MAX_NODE_DEPTH {
            return Err(self.invalid(format!(
                "node hierarchy deeper than {MAX_NODE_DEPTH} levels (cyclic children?) at node {}",
                node.index()
            )));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            self.desc
                .warnings
                .push(format!("node {}: non-finite transform, skipped", node.index()));
            return Ok(());
        }
        if let Some(mesh) = node.mesh() {
            match Placement::new(world) {
                Some(placement) => self.mesh(&mesh, placement)?,
                None => self.desc.warnings.push(format!(
                    "node {}: singular transform (scaled to zero), its mesh is skipped",
                    node.index()
                )),
            }
        }
        if let Some(cam) = node.camera() {
            match cam.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let c = Camera::from_world_matrix(world, p.yfov());
                    // The node places the camera: its name tells two nodes
                    // that share one camera object apart.
                    let name = node
                        .name()
                        .or(cam.name())
                        .map_or_else(|| format!("camera {}", self.desc.cameras.len() + 1), str::to_string);
                    let name = unique_name(&self.desc.cameras, name);
                    self.desc.cameras.push((name, c));
                    if camera.is_none() {
                        *camera = Some(c);
                    }
                }
                gltf::camera::Projection::Orthographic(_) => self.desc.warnings.push(format!(
                    "node {}: orthographic cameras are not supported, skipped",
                    node.index()
                )),
            }
        }
        if let Some(light) = node.light() {
            self.light(&light, world);
        }
        for child in node.children() {
            self.node(&child, world, depth + 1, camera)?;
        }
        Ok(())
    }

    fn light(&mut self, light: &gltf::khr_lights_punctual::Light, world: Mat4) {
        let c = light.color();
        let value = Rgb::new(c[0], c[1], c[2]) * light.intensity();
        let label = light
            .name()
            .map_or_else(|| format!("light {}", light.index()), |n| format!("light {n:?}"));
        if !value.is_finite() || value.min_element() < 0.0 {
            self.desc
                .warnings
                .push(format!("{label}: invalid colour/intensity, skipped"));
            return;
        }
        if light.range().is_some() {
            self.desc
                .warnings
                .push(format!("{label}: range cut-off ignored (inverse-square fall-off only)"));
        }
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(-Vec3::Z).try_normalize().unwrap_or(-Vec3::Z);
        let p = match light.kind() {
            LightKind::Point => PunctualLight::Point {
                position,
                intensity: value,
            },
            LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => PunctualLight::Spot {
                position,
                direction,
                intensity: value,
                inner_cone: inner_cone_angle,
                outer_cone: outer_cone_angle,
            },
            LightKind::Directional => PunctualLight::Directional {
                direction,
                irradiance: value,
            },
        };
        self.desc.lights.push(p);
    }

    fn mesh(&mut self, mesh: &gltf::Mesh, world: Placement) -> Result<(), LoadError> {
        for prim in mesh.primitives() {
            let label = format!(
                "mesh {} ({}) primitive {}",
                mesh.index(),
                mesh.name().unwrap_or("unnamed"),
                prim.index()
            );
            self.primitive(&prim, (mesh.index(), &label), world)?;
        }
        Ok(())
    }

    /// One primitive placed by `world`: its triangles copied into world
    /// space, or a placement of the primitive stored once when several
    /// nodes place it (see [`MIN_INSTANCED_TRIANGLES`]).
    fn primitive(
        &mut self,
        prim: &gltf::Primitive,
        (mesh, label): (usize, &str),
        world: Placement,
    ) -> Result<(), LoadError> {
        let key = (mesh, prim.index());
        let placed_often = self.uses.get(&mesh).is_some_and(|&n| n >= 2);
        let decoded: Rc<MeshDesc> = match self.decoded.get(&key) {
            Some(d) => Rc::clone(d),
            None => {
                let Some(d) = self.decode(prim, label)? else {
                    return Ok(());
                };
                let d = Rc::new(d);
                // Kept for the other placements; one placed once is
                // moved to world space in place below, not copied.
                if placed_often {
                    self.decoded.insert(key, Rc::clone(&d));
                }
                d
            }
        };
        self.instances += 1;
        let (progress, done, total) = &mut self.progress;
        *done += corner_count(prim);
        progress.set(LoadStage::Meshes, *done, *total);
        if placed_often && decoded.triangles.len() >= MIN_INSTANCED_TRIANGLES {
            let mesh = match self.shared.get(&key) {
                Some(&m) => m,
                None => {
                    self.desc.meshes.push((*decoded).clone());
                    let m = (self.desc.meshes.len() - 1) as u32;
                    self.shared.insert(key, m);
                    m
                }
            };
            self.desc.instances.push(MeshInstance {
                mesh,
                placement: world,
                id: self.instances,
            });
        } else {
            let mut placed = Rc::try_unwrap(decoded).unwrap_or_else(|d| (*d).clone());
            placed.place(&world);
            placed.instance = self.instances;
            self.desc.world_meshes.push(placed);
        }
        Ok(())
    }

    /// A primitive's attributes, triangles and tangents, checked, in
    /// object space; `None` (with a warning) for points and lines.
    fn decode(&mut self, prim: &gltf::Primitive, label: &str) -> Result<Option<MeshDesc>, LoadError> {
        use gltf::mesh::Mode;
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            self.desc
                .warnings
                .push(format!("{label}: {mode:?} primitives are not rendered"));
            return Ok(None);
        }
        let reader = prim.reader(buffer_data(self.buffers));
        let v = self.vertices(prim, &reader, label)?;
        let indices: Vec<u32> = match reader.read_indices() {
            Some(it) => it.into_u32().collect(),
            None if prim.indices().is_some() => {
                return Err(self.invalid(format!("{label}: index accessor lies outside its buffer")));
            }
            None => (0..v.positions.len() as u32).collect(),
        };
        if let Some(&bad) = indices.iter().find(|&&i| i as usize >= v.positions.len()) {
            return Err(self.invalid(format!(
                "{label}: vertex index {bad} out of range ({} vertices)",
                v.positions.len()
            )));
        }
        let material = match prim.material().index() {
            Some(i) if i < self.desc.materials.len() => i as u32,
            _ => self.default_material(),
        };
        let tris = triangle_indices(mode, &indices);
        let normal_mapped = self
            .desc
            .materials
            .get(material as usize)
            .is_some_and(|m| m.normal_texture.is_some());
        let Vertices {
            positions,
            normals,
            uvs,
            uvs1,
            colors,
        } = v;
        let mut mesh = MeshDesc {
            positions,
            normals,
            uvs,
            tangents: None,
            uvs1,
            colors,
            triangles: tris,
            material,
            instance: 0,
        };
        if normal_mapped {
            self.add_tangents(prim, &mut mesh, label);
        }
        Ok(Some(mesh))
    }

    /// A primitive's vertex attributes (object space); an attribute whose
    /// count differs from POSITION's is dropped.
    fn vertices<'a, 's, F>(
        &mut self,
        prim: &gltf::Primitive,
        reader: &gltf::mesh::Reader<'a, 's, F>,
        label: &str,
    ) -> Result<Vertices, LoadError>
    where
        F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
    {
        let positions = self.positions(prim, label)?;
        let n = positions.len();
        let data = buffer_data(self.buffers);
        let normals: Option<Vec<Vec3>> =
            attributes::read(prim, &gltf::Semantic::Normals, data).map(|v| v.into_iter().map(Vec3::from).collect());
        let normals = match normals {
            Some(ns) if ns.len() == n => Some(ns),
            Some(_) => {
                self.desc
                    .warnings
                    .push(format!("{label}: NORMAL count differs from POSITION, normals computed"));
                None
            }
            None => None,
        };
        let uv_set = |set| {
            attributes::read(prim, &gltf::Semantic::TexCoords(set), data)
                .map(|t| t.into_iter().map(Vec2::from).collect::<Vec<_>>())
                .filter(|t| t.len() == n)
        };
        let colors: Option<Vec<Vec4>> = reader
            .read_colors(0)
            .map(|c| {
                c.into_rgba_f32()
                    .map(|v| unit_color(Vec4::from_array(v)))
                    .collect::<Vec<_>>()
            })
            .filter(|c| c.len() == n);
        Ok(Vertices {
            positions,
            normals,
            uvs: uv_set(0),
            uvs1: uv_set(1),
            colors,
        })
    }

    /// Tangents for a normal-mapped primitive: its `TANGENT` attribute,
    /// else MikkTSpace's from the positions, normals and UVs (a vertex
    /// whose corners get different ones is split). None (with a warning:
    /// the map is then ignored there) without UVs or when MikkTSpace fails.
    fn add_tangents(&mut self, prim: &gltf::Primitive, mesh: &mut MeshDesc, label: &str) {
        let data = buffer_data(self.buffers);
        let from_file: Option<Vec<Vec4>> = attributes::read(prim, &gltf::Semantic::Tangents, data)
            .map(|v| v.into_iter().map(Vec4::from_array).collect::<Vec<_>>())
            .filter(|t| t.len() == mesh.positions.len() && t.iter().all(|v| v.is_finite()));
        if from_file.is_some() {
            mesh.tangents = from_file;
            return;
        }
        let Some(uvs) = &mesh.uvs else {
            self.desc
                .warnings
                .push(format!("{label}: normal map ignored (no TEXCOORD_0 to orient it)"));
            return;
        };
        match super::tangents::mikktspace_tangents(&mesh.positions, mesh.normals.as_deref(), uvs, &mesh.triangles) {
            Some(corners) => super::tangents::split_by_tangent(mesh, &corners),
            None => self
                .desc
                .warnings
                .push(format!("{label}: normal map ignored (no tangent frame from its UVs)")),
        }
    }

    /// A primitive's POSITION attribute, all of it.
    fn positions(&self, prim: &gltf::Primitive, label: &str) -> Result<Vec<Vec3>, LoadError> {
        let data = buffer_data(self.buffers);
        let positions: Vec<Vec3> = match attributes::read(prim, &gltf::Semantic::Positions, data) {
            Some(v) => v.into_iter().map(Vec3::from).collect(),
            None if prim.get(&gltf::Semantic::Positions).is_some() => {
                return Err(self.invalid(format!("{label}: POSITION accessor lies outside its buffer")));
            }
            None => return Err(self.invalid(format!("{label}: has no POSITION attribute"))),
        };
        let declared = prim.get(&gltf::Semantic::Positions).map_or(0, |a| a.count());
        if positions.len() != declared {
            return Err(self.invalid(format!(
                "{label}: POSITION accessor declares {declared} vertices but its buffer holds {}",
                positions.len()
            )));
        }
        Ok(positions)
    }
}

/// A primitive's size for the progress bar: its index count (its vertex
/// count without indices), as the file declares it.
fn corner_count(prim: &gltf::Primitive) -> usize {
    prim.indices()
        .or_else(|| prim.get(&gltf::Semantic::Positions))
        .map_or(0, |a| a.count())
}

/// What the gltf crate's readers take to find a buffer's bytes.
fn buffer_data<'s>(
    buffers: &'s [gltf::buffer::Data],
) -> impl for<'b> Fn(gltf::Buffer<'b>) -> Option<&'s [u8]> + Copy + 's {
    move |b| buffers.get(b.index()).map(|d| d.0.as_slice())
}

/// A `COLOR_0` value in [0, 1] (glTF's range; a non-finite one is white).
fn unit_color(c: Vec4) -> Vec4 {
    if c.is_finite() {
        c.clamp(Vec4::ZERO, Vec4::ONE)
    } else {
        Vec4::ONE
    }
}

/// The triangles of a triangle list, strip or fan (strips alternate their
/// winding back to the first triangle's).
fn triangle_indices(mode: gltf::mesh::Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    use gltf::mesh::Mode;
    match mode {
        Mode::Triangles => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (2..indices.len())
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i - 2], indices[i - 1], indices[i]]
                } else {
                    [indices[i - 1], indices[i - 2], indices[i]]
                }
            })
            .collect(),
        _ => (2..indices.len())
            .map(|i| [indices[0], indices[i - 1], indices[i]])
            .collect(),
    }
}

/// `name`, or `name 2`, `name 3`… when a camera already has it: cameras are
/// chosen by name (`render --camera`, `slurm --cameras`, the viewer).
fn unique_name(cameras: &[(String, Camera)], name: String) -> String {
    let taken = |n: &str| cameras.iter().any(|(c, _)| c == n);
    if !taken(&name) {
        return name;
    }
    (2..)
        .map(|i| format!("{name} {i}"))
        .find(|n| !taken(n))
        .expect("some suffix is free")
}
