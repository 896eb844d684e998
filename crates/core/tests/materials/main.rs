//! Materials as glTF files author them: alpha masks and blending, normal
//! maps, vertex colours and the second UV set, absorbing glass, emissive
//! textures (one test binary: each binary links the whole library).

mod absorption;
mod alpha;
mod camera_only;
mod emissive_texture;
mod mipmaps;
mod normal_map;

mod vertex_attributes;
