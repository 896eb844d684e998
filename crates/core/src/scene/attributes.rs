//! Vertex attributes as floats, whatever their encoding: glTF's floats, or
//! the 8- and 16-bit integers, normalized or not, that
//! `KHR_mesh_quantization` allows for positions, normals, tangents and
//! texture coordinates (mesh compressors and asset pipelines write them).
//!
//! Why not the gltf crate's readers: they take a position, normal or
//! tangent accessor as floats whatever its component type (its iterators
//! do not check it), so quantized data read through them would be
//! garbage; its texture-coordinate reader knows unsigned normalized
//! integers only.

use gltf::accessor::{DataType, Item, Iter};

/// Attribute `semantic` of `prim` as `N` floats per vertex; `None` when the
/// primitive has no such attribute, its accessor has another number of
/// components or a component type no attribute may have (32-bit integers),
/// or its data lies outside its buffer.
pub(super) fn read<'a, 's, F, const N: usize>(
    prim: &gltf::Primitive<'a>,
    semantic: &gltf::Semantic,
    buffer_data: F,
) -> Option<Vec<[f32; N]>>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
    [f32; N]: Item,
    [i8; N]: Item,
    [u8; N]: Item,
    [i16; N]: Item,
    [u16; N]: Item,
{
    let accessor = prim.get(semantic)?;
    if accessor.dimensions().multiplicity() != N {
        return None;
    }
    let normalized = accessor.normalized();
    Some(match accessor.data_type() {
        DataType::F32 => Iter::<[f32; N]>::new(accessor, buffer_data)?.collect(),
        DataType::I8 => convert(Iter::<[i8; N]>::new(accessor, buffer_data)?, |c| {
            signed(f32::from(c), 127.0, normalized)
        }),
        DataType::U8 => convert(Iter::<[u8; N]>::new(accessor, buffer_data)?, |c| {
            unsigned(f32::from(c), 255.0, normalized)
        }),
        DataType::I16 => convert(Iter::<[i16; N]>::new(accessor, buffer_data)?, |c| {
            signed(f32::from(c), 32767.0, normalized)
        }),
        DataType::U16 => convert(Iter::<[u16; N]>::new(accessor, buffer_data)?, |c| {
            unsigned(f32::from(c), 65535.0, normalized)
        }),
        DataType::U32 => return None,
    })
}

fn convert<T: Copy, const N: usize>(items: impl Iterator<Item = [T; N]>, f: impl Fn(T) -> f32) -> Vec<[f32; N]> {
    items.map(|v| v.map(&f)).collect()
}

/// A signed integer as glTF decodes it: normalized, `max(c / max, −1)`
/// (both −128 and −127 are −1); otherwise its value.
fn signed(c: f32, max: f32, normalized: bool) -> f32 {
    if normalized { (c / max).max(-1.0) } else { c }
}

/// An unsigned integer: normalized, `c / max`; otherwise its value.
fn unsigned(c: f32, max: f32, normalized: bool) -> f32 {
    if normalized { c / max } else { c }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_decode_as_gltf_specifies() {
        assert_eq!(signed(127.0, 127.0, true), 1.0);
        assert_eq!(signed(-127.0, 127.0, true), -1.0);
        assert_eq!(signed(-128.0, 127.0, true), -1.0);
        assert_eq!(signed(-32768.0, 32767.0, true), -1.0);
        assert_eq!(unsigned(255.0, 255.0, true), 1.0);
        assert_eq!(unsigned(65535.0, 65535.0, true), 1.0);
        assert_eq!(signed(-300.0, 32767.0, false), -300.0);
        assert_eq!(unsigned(300.0, 65535.0, false), 300.0);
    }
}
