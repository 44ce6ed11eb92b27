//! What [`search`](super::search) reports: every candidate with its scores, the winner's
//! margin, the reverse search's choice and the stage seconds ([`SearchReport`],
//! [`SearchResult`]).

use serde::{Deserialize, Serialize};

use crate::energy::{Orientation, SolveStats};
use crate::map::FunctionalMap;

use super::{Scores, Steering, sign_string};

/// Where a candidate came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CandidateKind {
    /// The descriptor-based functional map with this orientation term.
    Descriptors(Orientation),
    /// `diag(1, s_1, …)`: bit `l − 1` set means `s_l = −1`.
    Signs(u32),
    /// The descriptor-based solve with the signs `bits` (as [`CandidateKind::Signs`]) held by
    /// added descriptors ([`SearchOptions::lift_k`](crate::search::SearchOptions::lift_k)).
    Lifted(u32),
    /// The `i`-th kept anchor-triplet start ([`SearchOptions::anchor_count`](crate::search::SearchOptions::anchor_count)).
    Anchors(u32),
}

impl CandidateKind {
    /// A short label (`descriptors`, `descriptors-reversed`, `signs-+-++`, `lifted-+-++`,
    /// `anchors3`; the candidates of anchor starts carry the longer label of
    /// [`Candidate::label`]).
    pub fn label(&self, sign_k: usize) -> String {
        match self {
            CandidateKind::Descriptors(Orientation::Preserving) => "descriptors".into(),
            CandidateKind::Descriptors(Orientation::Reversing) => "descriptors-reversed".into(),
            CandidateKind::Signs(bits) => format!("signs{}", sign_string(*bits, sign_k)),
            CandidateKind::Lifted(bits) => format!("lifted{}", sign_string(*bits, sign_k)),
            CandidateKind::Anchors(i) => format!("anchors{i}"),
        }
    }
}

/// One candidate's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Where it came from.
    pub kind: CandidateKind,
    /// How it was refined.
    pub steering: Steering,
    /// [`CandidateKind::label`] (anchor starts: `anchors:a,b,c>A,B,C`, the source's and the
    /// target's anchors as sample positions), with `@dXcY` appended when refined with a
    /// steering other than the plain one.
    pub label: String,
    /// Its scores after the sampled ZoomOut.
    pub scores: Scores,
    /// The weighted total (lower is better).
    pub total: f64,
    /// Whether it was refined to [`SearchOptions::k_coarse`](crate::search::SearchOptions::k_coarse); `false`: pruned after
    /// [`SearchOptions::k_prune`](crate::search::SearchOptions::k_prune), its scores are those at that size.
    pub finalist: bool,
}

/// What [`search`](crate::search::search) considered and chose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchReport {
    /// Every candidate, in the order generated.
    pub candidates: Vec<Candidate>,
    /// Index of the winner in `candidates`.
    pub winner: usize,
    /// Total of the best candidate whose map differs from the winner's, minus the winner's
    /// (`None` when every candidate reached the same map). Small margins mean an uncertain choice.
    /// When the reverse search chose another winner ([`SearchReport::reverse`]), this is still
    /// the margin of the forward winner ([`ReverseReport::forward_winner`]), before that choice.
    pub margin: Option<f64>,
    /// Whether the margin of the first candidates was small enough for the search to go on
    /// with [`SearchOptions::extend_sign_k`](crate::search::SearchOptions::extend_sign_k) (the margin above is then that of all of them).
    #[serde(default)]
    pub extended: bool,
    /// Whether the margin was then still small enough for the lifted sign starts
    /// ([`SearchOptions::lift_k`](crate::search::SearchOptions::lift_k)).
    #[serde(default)]
    pub lifted: bool,
    /// Whether the margin was then still small enough for the anchor-triplet starts
    /// ([`SearchOptions::anchor_count`](crate::search::SearchOptions::anchor_count)).
    #[serde(default)]
    pub anchored: bool,
    /// Wall-clock seconds of the whole search.
    pub seconds: f64,
    /// Seconds of its parts: sampling both shapes (farthest points, biharmonic distances),
    /// the descriptor-based solves, the sampled ZoomOuts and scores of all candidates.
    pub part_seconds: SearchSeconds,
    /// Sampled ZoomOut runs that reached a state an earlier run had passed through, and so
    /// were answered with that run's outcome instead of being computed (the outcome is the
    /// same).
    #[serde(default)]
    pub reused_runs: usize,
    /// The reverse search, when the margin was small enough for it
    /// ([`SearchOptions::reverse_margin`](crate::search::SearchOptions::reverse_margin)).
    #[serde(default)]
    pub reverse: Option<ReverseReport>,
}

/// What the reverse search ([`SearchOptions::reverse_margin`](crate::search::SearchOptions::reverse_margin)) found and chose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReverseReport {
    /// The reverse search's own winner (its label) and margin.
    pub winner: String,
    /// The reverse search's margin (`None`: every reverse candidate reached the same map).
    pub margin: Option<f64>,
    /// The forward winner before the joint choice (index in [`SearchReport::candidates`]).
    pub forward_winner: usize,
    /// The reverse finalist paired with the chosen forward candidate (its label).
    pub paired: String,
    /// The chosen pair's cycle error ([`SearchOptions::w_cycle`](crate::search::SearchOptions::w_cycle)'s term, unweighted): the mean
    /// of the source and target samples' biharmonic distance to their image under the
    /// round trip, over the mean sample distance of each shape.
    pub cycle: f64,
    /// The chosen pair's joint score; the forward winner's best joint score is in
    /// `forward_joint`.
    pub joint: f64,
    /// The best joint score of the forward winner (with any reverse finalist).
    pub forward_joint: f64,
    /// Seconds of the reverse search and the joint choice.
    pub seconds: f64,
}

/// Seconds of the parts of [`search`](crate::search::search).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SearchSeconds {
    /// Farthest points, sample bases, biharmonic distances and probes of both shapes.
    pub sampling: f64,
    /// The descriptor-based functional-map solves.
    pub solves: f64,
    /// The sampled ZoomOut and the scores of every candidate.
    pub candidates: f64,
}

/// The result of [`search`](crate::search::search).
#[derive(Clone, Debug)]
pub struct SearchResult {
    /// The winner's functional map after the sampled ZoomOut (`k_coarse × k_coarse`, source →
    /// target), the start of the full ZoomOut.
    pub fmap: FunctionalMap,
    /// Every candidate's map after the sampled ZoomOut, in the order of `report.candidates`.
    pub candidate_maps: Vec<FunctionalMap>,
    /// The report.
    pub report: SearchReport,
    /// Convergence of the first descriptor-based solve (default when there is none).
    pub solve: SolveStats,
}
