//! How far a scene load has got: the loader and `Scene::build` store into
//! it as they go, a viewer's thread reads it to draw a progress bar. Plain
//! relaxed atomics: it is a display, not a synchronisation point, and
//! updating it costs nothing the load would notice.

use std::sync::atomic::{AtomicU8, AtomicU32, Ordering};

/// The parts of a load, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum LoadStage {
    /// Reading and parsing the file, its buffers and textures.
    Reading,
    /// Decoding the primitives placed in the scene (steps: their corners,
    /// so a big primitive counts for what it costs).
    Meshes,
    /// Building the BVH (one step a part of the world's tree).
    Bvh,
    /// The shading records and the light sampler.
    Finishing,
    Done,
}

impl LoadStage {
    const ALL: [LoadStage; 5] = [
        LoadStage::Reading,
        LoadStage::Meshes,
        LoadStage::Bvh,
        LoadStage::Finishing,
        LoadStage::Done,
    ];

    /// Where the stage starts and ends in the whole load, as a fraction:
    /// the shares of the 10 M-triangle scale scene's 16 s (reading 0.4 s,
    /// meshes 4.7 s, the BVH ~9 s, the rest ~2 s), which a big
    /// normal-mapped file resembles.
    fn span(self) -> (f32, f32) {
        match self {
            LoadStage::Reading => (0.0, 0.03),
            LoadStage::Meshes => (0.03, 0.33),
            LoadStage::Bvh => (0.33, 0.88),
            LoadStage::Finishing => (0.88, 1.0),
            LoadStage::Done => (1.0, 1.0),
        }
    }

    fn label(self) -> &'static str {
        match self {
            LoadStage::Reading => "reading the file",
            LoadStage::Meshes => "decoding meshes",
            LoadStage::Bvh => "building the BVH",
            LoadStage::Finishing => "shading tables and lights",
            LoadStage::Done => "done",
        }
    }
}

/// A load's progress: its stage and the steps done of the stage's total.
#[derive(Debug, Default)]
pub struct LoadProgress {
    stage: AtomicU8,
    done: AtomicU32,
    total: AtomicU32,
}

impl LoadProgress {
    pub fn new() -> LoadProgress {
        LoadProgress::default()
    }

    /// `done` of `total` steps of `stage` are done.
    pub fn set(&self, stage: LoadStage, done: usize, total: usize) {
        let clamp = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        self.stage.store(stage as u8, Ordering::Relaxed);
        self.done.store(clamp(done), Ordering::Relaxed);
        self.total.store(clamp(total), Ordering::Relaxed);
    }

    /// The stage and its steps `(done, total)` as last set.
    pub fn get(&self) -> (LoadStage, u32, u32) {
        let stage = LoadStage::ALL[(self.stage.load(Ordering::Relaxed) as usize).min(LoadStage::ALL.len() - 1)];
        (
            stage,
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// The whole load's fraction done, in `[0, 1]`: the stage's span
    /// (see `LoadStage::span`) filled by its steps.
    pub fn fraction(&self) -> f32 {
        let (stage, done, total) = self.get();
        let (start, end) = stage.span();
        let within = if total == 0 {
            0.0
        } else {
            (done as f32 / total as f32).min(1.0)
        };
        start + (end - start) * within
    }

    /// What is being done, for a progress bar: "building the BVH 3/10",
    /// or for steps too many to count in a bar "decoding meshes 45 %".
    pub fn describe(&self) -> String {
        match self.get() {
            (stage, _, total) if total <= 1 => stage.label().to_string(),
            (stage, done, total) if total <= 100 => format!("{} {done}/{total}", stage.label()),
            (stage, done, total) => format!("{} {} %", stage.label(), 100 * u64::from(done) / u64::from(total)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fraction_grows_through_the_stages_from_zero_to_one() {
        let p = LoadProgress::new();
        assert_eq!((p.fraction(), p.describe().as_str()), (0.0, "reading the file"));
        let mut last = 0.0;
        let steps = [
            (LoadStage::Reading, 1, 1),
            (LoadStage::Meshes, 0, 4),
            (LoadStage::Meshes, 3, 4),
            (LoadStage::Bvh, 0, 10),
            (LoadStage::Bvh, 10, 10),
            (LoadStage::Finishing, 0, 1),
            (LoadStage::Done, 1, 1),
        ];
        for (stage, done, total) in steps {
            p.set(stage, done, total);
            let f = p.fraction();
            assert!(f >= last && f <= 1.0, "{stage:?} {done}/{total}: {f} after {last}");
            last = f;
        }
        assert_eq!(last, 1.0);
        p.set(LoadStage::Meshes, 3, 4);
        assert_eq!(p.describe(), "decoding meshes 3/4");
        p.set(LoadStage::Meshes, 4_500_000, 10_000_000);
        assert_eq!(p.describe(), "decoding meshes 45 %");
    }
}
