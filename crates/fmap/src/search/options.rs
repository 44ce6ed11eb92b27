//! The options of [`search`](super::search): what candidates it considers, how they are
//! refined and scored, and when it extends itself ([`SearchOptions`], [`InitSearch`],
//! [`Steering`]).

use serde::{Deserialize, Serialize};

use crate::energy::Orientation;

/// Options of [`search`](crate::search::search).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SearchOptions {
    /// Farthest-point samples per shape (default 300).
    pub n_samples: usize,
    /// Eigenpairs in the biharmonic distances of the distortion score (default 60).
    pub k_dist: usize,
    /// Size of the sign-flip candidates `diag(1, ±1, …)` (default 6: 32 candidates; 0 or 1
    /// disables them).
    pub sign_k: usize,
    /// The descriptor-based solves included as starts, one per orientation term (default
    /// preserving only: adding the reversing one changed no choice on the 107 TOSCA_r and FAUST_r
    /// test pairs; empty: none).
    pub descriptor_orientations: Vec<Orientation>,
    /// Size the sampled ZoomOut grows every candidate to (default 40).
    pub k_coarse: usize,
    /// The sampled ZoomOut grows `k` by one up to this size (default 20) ...
    pub fine_until: usize,
    /// ... and by this step after it (default 2).
    pub step: usize,
    /// The ways every start is refined: each [`Steering`] is one sampled ZoomOut per start
    /// (default: the plain ZoomOut, and one steered by the chiral descriptors with weight 1).
    pub steering: Vec<Steering>,
    /// Number of chiral descriptor pairs (default 12: WKS columns `(a, a + 5)` spread over
    /// the energies).
    pub chiral_pairs: usize,
    /// The chiral descriptors are low-passed onto this many eigenfunctions (default 40; 0 keeps
    /// them raw).
    pub chiral_smooth: usize,
    /// Weight of [`Scores::chirality`](crate::search::Scores::chirality) in the total (default 1).
    pub w_chirality: f64,
    /// Every run is first refined to this size and scored (default 16) ...
    pub k_prune: usize,
    /// ... and only the best this many distinct ones go on to `k_coarse` (default 0: every run
    /// goes on; pruning at k = 16 with a beam of 12 lost correct candidates on 3 of 107 test
    /// pairs).
    pub beam: usize,
    /// Weight of [`Scores::laplacian`](crate::search::Scores::laplacian) in the total (default 10).
    pub w_laplacian: f64,
    /// Weight of [`Scores::orientation`](crate::search::Scores::orientation) in the total (default 1).
    pub w_orientation: f64,
    /// Weight of [`Scores::descriptor`](crate::search::Scores::descriptor) in the total (default 0.3).
    pub w_descriptor: f64,
    /// Weight of [`Scores::round_trip`](crate::search::Scores::round_trip) in the total (default 0).
    pub w_round_trip: f64,
    /// When the winner's margin ([`SearchReport::margin`](crate::search::SearchReport::margin)) is below `extend_margin`, the
    /// search goes on with the sign patterns of this many eigenfunctions that flip one beyond
    /// `sign_k` (default 8: 96 more starts; `sign_k` or less: never) ...
    pub extend_sign_k: usize,
    /// ... this margin (default 0.15).
    pub extend_margin: f64,
    /// Lifted sign starts: when the margin (after the extension) is below `lift_margin`, the
    /// descriptor-based solve of size `k0` is repeated once per sign pattern of the first
    /// `lift_k` − 1 non-constant eigenfunctions, with those eigenfunctions added as descriptors
    /// (the target's sign-flipped, weight [`SearchOptions::lift_weight`]), so that each start
    /// holds its low block and the descriptors fill in the rest. ZoomOut can leave a right
    /// start of size 6–10 while it keeps one of size 20 (docs/RESULTS.md, michael12-michael9),
    /// and these starts also hold the front and back of bodies that the plain sign starts turn
    /// (resampled SCAPE) (default 6: `lift_k` solves of one assembled problem and 32 more runs;
    /// 0 or 1: never) ...
    pub lift_k: usize,
    /// ... this margin (default 0.3: chosen on the odd lines of the four benchmarks' pair lists,
    /// confirmed on the even ones; docs/RESULTS.md) ...
    pub lift_margin: f64,
    /// ... and the weight of the added eigenfunctions, relative to the mean descriptor column
    /// (default 1).
    pub lift_weight: f64,
    /// The lifted starts are refined with every [`SearchOptions::steering`] (default false:
    /// with the plain sampled ZoomOut only, [`Steering::default`], whether or not `steering`
    /// lists it; the descriptors already shaped them,
    /// and the chiral steering won on 3 of the 51 pairs where the lift changed the map, for
    /// twice the runs).
    pub lift_steered: bool,
    /// Anchor-triplet starts ([`CandidateKind::Anchors`](crate::search::CandidateKind::Anchors)): when the margin (after the lifted
    /// stage) is below `anchor_margin`, the first this many source samples (farthest-point
    /// order: the extremities first) are matched by descriptor to target samples, triples of
    /// matches whose biharmonic distances agree with the source's are extended to every sample
    /// by trilateration, and the best [`SearchOptions::anchor_keep`] distinct maps start the
    /// sampled ZoomOut with every [`SearchOptions::steering`] (default 8; below 3: never). These
    /// starts do not depend on the low eigenfunctions agreeing, which every other start does;
    /// the search costs about 7 % more when they are always made (docs/RESULTS.md) ...
    pub anchor_count: usize,
    /// ... target anchors among the first this many target samples in farthest-point order
    /// (default 150) ...
    pub anchor_pool: usize,
    /// ... this many target candidates per source anchor, nearest by descriptor (default 6) ...
    pub anchor_matches: usize,
    /// ... this many distinct starts kept (by the total of [`Scores`](crate::search::Scores) of the trilaterated map
    /// and its fitted functional map; `4 · anchor_keep` triplets are trilaterated; default 8;
    /// 0: never) ...
    pub anchor_keep: usize,
    /// ... each start the `anchor_k × anchor_k` functional map fitting its sample map (default
    /// 8; capped by `k_coarse`, the sample counts and the eigenpairs) ...
    pub anchor_k: usize,
    /// ... and this margin (default 0.3, as [`SearchOptions::lift_margin`]: on the odd lines of
    /// the four benchmarks' pair lists every threshold from 0.15 up gave the same maps as always
    /// making them; docs/RESULTS.md).
    pub anchor_margin: f64,
    /// The reverse search: when the margin (after every stage above) is still below
    /// `reverse_margin` (not when it is `None`: every candidate reached the same map), the
    /// whole search is run again from the target to the source (without
    /// this stage), and the winner becomes the forward finalist `i` of the lowest joint score
    /// `total_i + total_j + w_cycle · cycle(i, j)` over the reverse finalists `j`
    /// ([`ReverseReport`](crate::search::ReverseReport)): two maps that score well and undo each other. The two directions'
    /// scores are independent evidence; a wrong map in one direction (a twist of the body, a
    /// swap of limbs) is rarely matched by an equally good wrong map in the other, which then
    /// pays the cycle penalty (default 0: never. With 0.1 it repaired 3 of the 7 failures of
    /// SHREC'19 and made a right TOSCA_r pair wrong, so it is not the default; docs/RESULTS.md,
    /// "The reverse search (an option, not the default)") ...
    pub reverse_margin: f64,
    /// ... and the weight of the cycle error in the joint score (default 1; finite and ≥ 0).
    pub w_cycle: f64,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            n_samples: 300,
            k_dist: 60,
            sign_k: 6,
            descriptor_orientations: vec![Orientation::Preserving],
            k_coarse: 40,
            fine_until: 20,
            step: 2,
            steering: vec![
                Steering::default(),
                Steering {
                    descriptors: 0.0,
                    chiral: 1.0,
                },
            ],
            chiral_pairs: 12,
            chiral_smooth: 40,
            w_chirality: 1.0,
            k_prune: 16,
            beam: 0,
            w_laplacian: 10.0,
            w_orientation: 1.0,
            w_descriptor: 0.3,
            w_round_trip: 0.0,
            extend_sign_k: 8,
            extend_margin: 0.15,
            lift_k: 6,
            lift_margin: 0.3,
            lift_weight: 1.0,
            lift_steered: false,
            anchor_count: 8,
            anchor_pool: 150,
            anchor_matches: 6,
            anchor_keep: 8,
            anchor_k: 8,
            anchor_margin: 0.3,
            reverse_margin: 0.0,
            w_cycle: 1.0,
        }
    }
}

/// The `--init-search` setting of `spatialmaps match` and the bench tasks: `off` (no search,
/// the published single start) or `K` ([`SearchOptions::sign_k`], 1–12).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitSearch {
    /// No search: the published single start.
    Off,
    /// Sign flips of this many leading eigenfunctions.
    Signs(usize),
}

impl std::str::FromStr for InitSearch {
    type Err = String;

    /// `off` or a number 1–12.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s == "off" {
            return Ok(InitSearch::Off);
        }
        match s.parse::<usize>() {
            Ok(k) if (1..=12).contains(&k) => Ok(InitSearch::Signs(k)),
            _ => Err(format!("expected `off` or a number 1–12, got `{s}`")),
        }
    }
}

impl InitSearch {
    /// Applies the setting to the pipeline's search options
    /// ([`crate::PipelineOptions::search`]); `Signs` leaves a disabled search disabled.
    pub fn apply(self, search: &mut Option<SearchOptions>) {
        match self {
            InitSearch::Off => *search = None,
            InitSearch::Signs(k) => {
                if let Some(so) = search.as_mut() {
                    so.sign_k = k;
                }
            }
        }
    }
}

/// Weights of pointwise features in the sampled ZoomOut's point-map search: the nearest
/// neighbour is sought in the joint space of the spectral embedding and these features scaled
/// by the weights. Both 0: the plain ZoomOut.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Steering {
    /// Weight of the (intrinsic) descriptors.
    pub descriptors: f64,
    /// Weight of the chiral descriptors ([`spectral::chiral_descriptors`], low-passed).
    pub chiral: f64,
}
