//! Accumulators of a chunk and of the whole run, their merge, and their
//! binary form (for other processes and for checkpoints).

use super::sampler::Layout;
use crate::error::{Error, Result};
use crate::stats::{CellQuantiles, CellSpec, Histogram, Moments};
use serde::{Deserialize, Serialize, de::DeserializeOwned};

/// One sampled value: (path, output index, variable index, value).
pub type Sample = (u64, u32, u16, f64);

/// What every cell's accumulators are fixed to before the run (from the
/// scene and the pilot leaf): quantile reference and atoms, histogram range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSetup {
    pub specs: Vec<CellSpec>,
    pub ranges: Vec<(f64, f64)>,
    /// Paths in the pilot this came from (min(LEAF, paths)): a run with
    /// another pilot size would have another setup.
    pub pilot: u64,
}

/// Results of one chunk, paths [first, first + count): moments per leaf
/// (merged later in leaf order), one sketch per cell, event hits per (event,
/// output interval), sampled values.
#[derive(Clone, Serialize, Deserialize)]
pub struct ChunkAcc {
    pub first: u64,
    pub count: u64,
    /// Per leaf, `Layout::cells()` moments: values, then hitting times.
    pub leaves: Vec<Vec<Moments>>,
    pub sketches: Vec<CellQuantiles>,
    /// One per cell when the scene asks for histograms, else empty.
    pub hists: Vec<Histogram>,
    /// First hits of event e in output interval k, at e * times + k.
    pub hits: Vec<u64>,
    pub hit_sketches: Vec<CellQuantiles>,
    pub samples: Vec<Sample>,
}

impl ChunkAcc {
    pub fn new(layout: &Layout, setup: &CellSetup, first: u64) -> Self {
        let slots = layout.events.len() * layout.times.len();
        let bins = layout.histogram_bins as usize;
        ChunkAcc {
            first,
            count: 0,
            leaves: Vec::new(),
            sketches: vec![CellQuantiles::new(layout.quantile_accuracy); layout.value_cells()],
            hists: if bins == 0 {
                Vec::new()
            } else {
                setup
                    .ranges
                    .iter()
                    .map(|&(lo, hi)| Histogram::new(lo, hi, bins))
                    .collect()
            },
            hits: vec![0; slots],
            hit_sketches: vec![CellQuantiles::new(layout.quantile_accuracy); slots],
            samples: Vec::new(),
        }
    }

    /// Append the chunk that follows this one. Leaves stay separate, so a
    /// run absorbing the joined chunk merges exactly what it would have
    /// merged chunk by chunk: the tables do not change bitwise.
    pub fn append(&mut self, o: ChunkAcc) -> Result<()> {
        if o.first != self.first + self.count {
            return Err(Error::invalid(
                "accumulator",
                format!("paths [{}, {})", o.first, o.first + o.count),
                format!(
                    "does not follow paths [{}, {}): chunks merge in path order",
                    self.first,
                    self.first + self.count
                ),
            ));
        }
        check_shape(self.sketches.len(), o.sketches.len())?;
        self.leaves.extend(o.leaves);
        merge_into(&mut self.sketches, &o.sketches, CellQuantiles::merge);
        merge_into(&mut self.hists, &o.hists, Histogram::merge);
        for (g, n) in self.hits.iter_mut().zip(&o.hits) {
            *g += n;
        }
        merge_into(
            &mut self.hit_sketches,
            &o.hit_sketches,
            CellQuantiles::merge,
        );
        self.samples.extend(o.samples);
        self.count += o.count;
        Ok(())
    }
}

fn merge_into<T>(into: &mut [T], from: &[T], f: impl Fn(&mut T, &T)) {
    for (g, x) in into.iter_mut().zip(from) {
        f(g, x);
    }
}

/// Whether decoded accumulators fit `layout` (bytes may come from anywhere):
/// every vector its length, every sampled value a valid cell.
fn check_parts(
    layout: &Layout,
    sketches: &[CellQuantiles],
    hists: &[Histogram],
    hits: &[u64],
    hit_sketches: &[CellQuantiles],
    samples: &[Sample],
) -> Result<()> {
    let slots = layout.events.len() * layout.times.len();
    let bins = layout.histogram_bins as usize;
    check_shape(layout.value_cells(), sketches.len())?;
    check_shape(
        if bins == 0 { 0 } else { layout.value_cells() },
        hists.len(),
    )?;
    if let Some(h) = hists.iter().find(|h| h.counts.len() != bins + 2) {
        return Err(Error::invalid(
            "accumulator",
            format!("{} histogram slots", h.counts.len()),
            format!("this scene has {bins} bins (+2 outside)"),
        ));
    }
    check_shape(slots, hits.len())?;
    check_shape(slots, hit_sketches.len())?;
    let accuracy = layout.quantile_accuracy;
    if !sketches
        .iter()
        .chain(hit_sketches)
        .all(|s| s.consistent(accuracy))
    {
        return Err(Error::invalid(
            "accumulator",
            "<quantile sketch>",
            format!("a quantile sketch is malformed or not of this scene's accuracy {accuracy}"),
        ));
    }
    if samples
        .iter()
        .any(|&(_, k, v, _)| k as usize >= layout.times.len() || v as usize >= layout.vars.len())
    {
        return Err(Error::invalid(
            "accumulator",
            "<sampled values>",
            "a sampled value lies outside this scene's output times or variables",
        ));
    }
    Ok(())
}

impl ChunkAcc {
    /// Whether these (decoded) accumulators fit `layout`.
    pub fn check_layout(&self, layout: &Layout) -> Result<()> {
        check_parts(
            layout,
            &self.sketches,
            &self.hists,
            &self.hits,
            &self.hit_sketches,
            &self.samples,
        )?;
        for leaf in &self.leaves {
            check_shape(layout.cells(), leaf.len())?;
        }
        Ok(())
    }
}

impl RunAcc {
    /// Whether these (decoded) accumulators fit `layout`.
    pub fn check_layout(&self, layout: &Layout) -> Result<()> {
        check_parts(
            layout,
            &self.sketches,
            &self.hists,
            &self.hits,
            &self.hit_sketches,
            &self.samples,
        )?;
        check_shape(layout.cells(), self.moments.len())?;
        check_shape(layout.value_cells(), self.setup.specs.len())?;
        check_shape(layout.value_cells(), self.setup.ranges.len())?;
        if let Some(t) = &self.tail {
            t.check_layout(layout)?;
        }
        Ok(())
    }
}

fn check_shape(want: usize, got: usize) -> Result<()> {
    if want == got {
        Ok(())
    } else {
        Err(Error::invalid(
            "accumulator",
            format!("{got} cells"),
            format!("does not match this scene's {want} cells"),
        ))
    }
}

/// The whole run's accumulators: everything the tables need, so that a
/// checkpoint of it can be resumed or extended.
#[derive(Clone, Serialize, Deserialize)]
pub struct RunAcc {
    pub moments: Vec<Moments>,
    pub sketches: Vec<CellQuantiles>,
    pub hists: Vec<Histogram>,
    pub hits: Vec<u64>,
    pub hit_sketches: Vec<CellQuantiles>,
    pub samples: Vec<Sample>,
    /// Paths absorbed: [0, paths), also the next path to run.
    pub paths: u64,
    pub setup: CellSetup,
    /// A last, partial leaf (fewer than `LEAF` paths), kept apart: a longer
    /// run would have a full leaf there, so extending the run drops it and
    /// simulates that leaf anew. The tables include it (see `view`).
    pub tail: Option<ChunkAcc>,
}

impl RunAcc {
    pub fn new(layout: &Layout, setup: CellSetup) -> Self {
        let c = ChunkAcc::new(layout, &setup, 0);
        RunAcc {
            setup,
            moments: vec![Moments::default(); layout.cells()],
            sketches: c.sketches,
            hists: c.hists,
            hits: c.hits,
            hit_sketches: c.hit_sketches,
            samples: Vec::new(),
            paths: 0,
            tail: None,
        }
    }

    /// The accumulators with the tail merged in: what the tables show.
    pub fn view(&self) -> std::borrow::Cow<'_, RunAcc> {
        match &self.tail {
            None => std::borrow::Cow::Borrowed(self),
            Some(t) => {
                let mut all = self.clone();
                all.tail = None;
                all.paths -= t.count;
                // The tail follows the merged paths, so this cannot fail.
                let _ = all.absorb_whole(t.clone());
                std::borrow::Cow::Owned(all)
            }
        }
    }

    /// Forget the tail, so that the run continues at a leaf boundary.
    pub fn drop_tail(&mut self) {
        if let Some(t) = self.tail.take() {
            self.paths -= t.count;
        }
    }

    /// Absorb chunks strictly in path order: the next chunk must start at
    /// `self.paths`, and its leaves merge one by one in order. A chunk of
    /// less than one leaf becomes the tail (it can only be the last).
    pub fn absorb(&mut self, c: ChunkAcc) -> Result<()> {
        if self.tail.is_some() {
            return Err(Error::invalid(
                "accumulator",
                format!("paths [{}, {})", c.first, c.first + c.count),
                format!(
                    "follows a partial leaf ending at path {}: only the last chunk may be partial",
                    self.paths
                ),
            ));
        }
        if c.count < super::LEAF && c.first == self.paths {
            check_shape(self.sketches.len(), c.sketches.len())?;
            self.paths += c.count;
            self.tail = Some(c);
            return Ok(());
        }
        self.absorb_whole(c)
    }

    fn absorb_whole(&mut self, c: ChunkAcc) -> Result<()> {
        if c.first != self.paths {
            return Err(Error::invalid(
                "accumulator",
                format!("paths [{}, {})", c.first, c.first + c.count),
                format!(
                    "the run has paths [0, {}): chunks merge in path order",
                    self.paths
                ),
            ));
        }
        check_shape(self.sketches.len(), c.sketches.len())?;
        check_shape(self.hists.len(), c.hists.len())?;
        for leaf in &c.leaves {
            check_shape(self.moments.len(), leaf.len())?;
            for (g, m) in self.moments.iter_mut().zip(leaf) {
                g.merge(m);
            }
        }
        merge_into(&mut self.sketches, &c.sketches, CellQuantiles::merge);
        merge_into(&mut self.hists, &c.hists, Histogram::merge);
        for (g, n) in self.hits.iter_mut().zip(&c.hits) {
            *g += n;
        }
        merge_into(
            &mut self.hit_sketches,
            &c.hit_sketches,
            CellQuantiles::merge,
        );
        self.samples.extend(c.samples);
        self.paths += c.count;
        Ok(())
    }
}

/// What a byte string holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    Setup = 1,
    Chunk = 2,
    Run = 3,
    /// An MLMC run's state between rounds (`mlmc::State`).
    MlmcState = 4,
    /// An MLMC batch's block sums.
    MlmcBatch = 5,
}

/// Binary form: MAGIC, FORMAT_VERSION (u16 LE), the kind (u8), the scene
/// fingerprint (u64 LE), then the value in postcard (varint integers, IEEE
/// f64 little-endian, so every bit survives). Version 2: the quantile
/// sketches are the crate's own (`stats::sketch`), no longer `sketches-ddsketch`'s.
pub const MAGIC: &[u8; 8] = b"STOCHACC";
pub const FORMAT_VERSION: u16 = 2;
const HEADER: usize = 8 + 2 + 1 + 8;

pub fn encode<T: Serialize>(kind: Kind, fingerprint: u64, value: &T) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.push(kind as u8);
    out.extend_from_slice(&fingerprint.to_le_bytes());
    // Serializing plain structs into a Vec cannot fail.
    postcard::to_extend(value, out).unwrap_or_default()
}

/// The fingerprint and value of `bytes`, which must be of `kind`; any other
/// content is an error naming `what` (e.g. a checkpoint file).
pub fn decode<T: DeserializeOwned>(bytes: &[u8], kind: Kind, what: &str) -> Result<(u64, T)> {
    let bad = |reason: String| Error::invalid(what, format!("<{} bytes>", bytes.len()), reason);
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(bad("not stochpore accumulators (bad magic)".into()));
    }
    let version = u16::from_le_bytes([bytes[8], bytes[9]]);
    if version != FORMAT_VERSION {
        return Err(bad(format!(
            "format version {version}; this build reads version {FORMAT_VERSION}"
        )));
    }
    if bytes[10] != kind as u8 {
        return Err(bad(format!(
            "holds kind {} where kind {} ({kind:?}) was expected",
            bytes[10], kind as u8
        )));
    }
    let mut fp = [0u8; 8];
    fp.copy_from_slice(&bytes[11..19]);
    let value = postcard::from_bytes(&bytes[HEADER..])
        .map_err(|e| bad(format!("corrupt or truncated: {e}")))?;
    Ok((u64::from_le_bytes(fp), value))
}
