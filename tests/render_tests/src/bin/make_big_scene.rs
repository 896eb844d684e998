//! Writes the scale scene of `render_tests::big_scene` into a folder, for
//! the figures in docs/assets.md:
//! `cargo run --release -p render_tests --bin make_big_scene -- DIR [GRID]`
//! (GRID 710 = 1.0 M ground triangles, the default; 2237 = 10.0 M).

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(dir) = args.next() else {
        eprintln!("usage: make_big_scene DIR [GRID]  (GRID 710 = 1 M triangles, 2237 = 10 M)");
        std::process::exit(2);
    };
    let grid = match args.next().map(|g| g.parse::<u32>()) {
        None => 710,
        Some(Ok(g)) if (1..=20_000).contains(&g) => g,
        Some(_) => {
            eprintln!("GRID must be a whole number from 1 to 20000");
            std::process::exit(2);
        }
    };
    match render_tests::big_scene::write(std::path::Path::new(&dir), grid) {
        Ok(w) => println!(
            "{} ({} triangles), lit by {} (--env)",
            w.gltf.display(),
            w.triangles,
            w.sky.display()
        ),
        Err(e) => {
            eprintln!("writing {dir}: {e}");
            std::process::exit(1);
        }
    }
}
