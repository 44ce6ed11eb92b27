//! The stages several methods share on one pair, each computed once ([`Shared`]), and the
//! continuation of a ZoomOut run ([`continue_zoomout`](crate::continue_zoomout)) that the spatial map's start uses.

use std::sync::Arc;
use std::time::Instant;

use fmap::{FmapError, FunctionalMap, InitialSolve, PipelineOptions, PreparedShape, SolveStats};
use meshio::SurfacePoint;

use crate::{Method, MethodRun, Options, PipelineError, Progress, Result, spatial_from};

/// ZoomOut continued from a finished ZoomOut run `run` to size `k_final` (clamped to the
/// bases; the step, the sub-sampling rule, the bijective threshold and the descriptor guide of
/// `fmap_opts.zoomout`, the guide with the shapes' WKS descriptors: the spatial map's start
/// passes [`Options::continuation_options`], which makes it bijective by default and guided when [`Options::spatial_zoomout_descriptors`] is set). With the run's own step
/// this is the same iteration, so the result is that of a ZoomOut to `k_final` from the
/// start; another step continues it in that step. `run` is returned unchanged
/// when its map is already that large. Its `timings.refine` and the `fmap`, `vertex_map` and
/// `points` are updated. Cost: the ZoomOut steps above the run's size, O(n m k) each.
///
/// # Errors
/// [`PipelineError::Fmap`](crate::PipelineError::Fmap) when ZoomOut fails.
pub fn continue_zoomout(
    src: &PreparedShape,
    tgt: &PreparedShape,
    run: &MethodRun,
    k_final: usize,
    fmap_opts: &PipelineOptions,
) -> Result<MethodRun> {
    let k = k_final.min(src.basis.k()).min(tgt.basis.k());
    if k <= run.fmap.k_source().max(run.fmap.k_target()) {
        return Ok(run.clone());
    }
    let t = Instant::now();
    let zo = fmap::ZoomOutOptions {
        k_final: k,
        ..fmap_opts.zoomout.clone()
    };
    let (fm, map) = fmap::zoomout_auto_with_descriptors(
        &run.fmap,
        (&src.mesh, &src.basis),
        (&tgt.mesh, &tgt.basis),
        Some((src.descriptors.as_ref(), tgt.descriptors.as_ref())),
        &zo,
    )?;
    let mut out = run.clone();
    out.timings.refine += t.elapsed().as_secs_f64();
    out.points = map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    out.vertex_map = map;
    out.fmap = fm;
    Ok(out)
}

/// Sparse matches and the seconds they took.
type Matches = (Vec<(u32, u32)>, f64);

/// An initial functional map, its solver record, the search report (if it was searched) and the
/// seconds of the solve.
type Solve = (
    FunctionalMap,
    SolveStats,
    Option<fmap::search::SearchReport>,
    f64,
);

/// A spectral run's method and the size ZoomOut ran to when it is not `fmap.zoomout.k_final`.
type SpectralKey = (fmap::Method, Option<usize>);

/// The stages several methods share, each computed at most once.
pub(crate) struct Shared<'a> {
    src: &'a PreparedShape,
    tgt: &'a PreparedShape,
    opts: &'a Options,
    /// Sparse matches and their seconds.
    matches: Option<Result<Matches>>,
    /// Initial functional maps and their solve seconds, per solve.
    solves: Vec<(InitialSolve, Result<Solve>)>,
    /// Finished spectral runs (ZoomOut is used by `zoomout` and `spatial`), by method and the
    /// size ZoomOut was run to when it is not `fmap.zoomout.k_final`.
    spectral: Vec<(SpectralKey, Result<MethodRun>)>,
    /// Seconds of the timed stages computed since the last [`Shared::take_computed`].
    computed: f64,
    /// Whether the `zoomout` method is also run on this pair (then the spatial start
    /// continues its run instead of running ZoomOut to the larger size on its own).
    pub(crate) zoomout_wanted: bool,
}

impl<'a> Shared<'a> {
    /// Nothing computed yet.
    pub(crate) fn new(src: &'a PreparedShape, tgt: &'a PreparedShape, opts: &'a Options) -> Self {
        Shared {
            src,
            tgt,
            opts,
            matches: None,
            solves: Vec::new(),
            spectral: Vec::new(),
            computed: 0.0,
            zoomout_wanted: false,
        }
    }

    fn take_computed(&mut self) -> f64 {
        std::mem::take(&mut self.computed)
    }

    fn matches(&mut self) -> Result<Matches> {
        if self.matches.is_none() {
            let t = Instant::now();
            let r = fmap::sparse_matches(self.src, self.tgt, &self.opts.fmap);
            let secs = t.elapsed().as_secs_f64();
            self.computed += secs;
            self.matches = Some(r.map(|m| (m, secs)).map_err(PipelineError::from));
        }
        self.matches.clone().expect("just set")
    }

    fn solve(&mut self, which: InitialSolve) -> Result<Solve> {
        if let Some((_, r)) = self.solves.iter().find(|(w, _)| *w == which) {
            return r.clone();
        }
        let r = self.matches().and_then(|(m, _)| {
            let t = Instant::now();
            let (fm, stats, report) =
                fmap::initial_fmap_searched(self.src, self.tgt, which, &m, &self.opts.fmap)?;
            let secs = t.elapsed().as_secs_f64();
            self.computed += secs;
            Ok((fm, stats, report, secs))
        });
        self.solves.push((which, r.clone()));
        r
    }

    /// The spectral method `m`, computed once; `other_seconds` of the run is the time spent on
    /// it outside the timed stages.
    fn spectral(&mut self, m: fmap::Method) -> Result<MethodRun> {
        self.spectral_to(m, None)
    }

    /// [`Shared::spectral`], with ZoomOut run to `zoomout_k` instead of `fmap.zoomout.k_final`
    /// when given (the initial solve, and so the search, is the same).
    fn spectral_to(&mut self, m: fmap::Method, zoomout_k: Option<usize>) -> Result<MethodRun> {
        let key = (m, zoomout_k);
        if let Some((_, r)) = self.spectral.iter().find(|(k, _)| *k == key) {
            return r.clone();
        }
        let t0 = Instant::now();
        self.take_computed();
        let r = (|| -> Result<MethodRun> {
            let (matches, t_match) = self.matches()?;
            let (initial, solve, init_search, t_solve) = self.solve(m.initial_solve())?;
            let t = Instant::now();
            let mut fmap_opts = std::borrow::Cow::Borrowed(&self.opts.fmap);
            if let Some(k) = zoomout_k {
                // the spatial start: ZoomOut to k at once, the steps above the size ZoomOut
                // to its own k_final reaches being its continuation
                let from = (self.opts.fmap.zoomout)
                    .reached_size(initial.k_source().max(initial.k_target()));
                let zo = &mut fmap_opts.to_mut().zoomout;
                zo.k_final = k;
                self.opts.set_continuation_thresholds(zo, from);
            }
            let (mut fm, mut map) = fmap::refine_fmap(self.src, self.tgt, initial, m, &fmap_opts)?;
            let mut t_refine = t.elapsed().as_secs_f64();
            self.computed += t_refine;
            let (mut init_search, mut t_solve) = (init_search, t_solve);
            let mut reverse_search = None;
            if let (fmap::Method::ZoomOut, None, Some(report)) = (m, zoomout_k, &init_search) {
                let (choice, rerun) = self.reverse_rule(report, &map, &matches)?;
                if let Some((initial, report, secs)) = rerun {
                    t_solve += secs;
                    if choice.as_ref().is_some_and(|c| c.changed) {
                        let t = Instant::now();
                        (fm, map) = fmap::refine_fmap(self.src, self.tgt, initial, m, &fmap_opts)?;
                        let secs = t.elapsed().as_secs_f64();
                        self.computed += secs;
                        t_refine += secs;
                    }
                    init_search = Some(report);
                }
                reverse_search = choice;
            }
            let mut timings = fmap::Timings {
                matching: t_match,
                fm_solve: t_solve,
                ..Default::default()
            };
            if m.refines() {
                timings.refine = t_refine;
            } else {
                timings.p2p = t_refine;
            }
            let points = map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
            Ok(MethodRun {
                method: Method::from_spectral(m),
                vertex_map: map,
                points,
                fmap: fm,
                spatial: None,
                matches,
                solve,
                init_search,
                timings,
                spatial_seconds: None,
                other_seconds: 0.0,
                descriptor_guide: None,
                reverse_search,
            })
        })();
        let other = (t0.elapsed().as_secs_f64() - self.take_computed()).max(0.0);
        let r = r.map(|mut run| {
            run.other_seconds = other;
            run
        });
        self.spectral.push((key, r.clone()));
        r
    }

    /// The adaptive reverse search ([`Options::reverse_search`]) on a ZoomOut run whose search
    /// reported `report` and whose map is `map`: the decision, and when the reverse search ran,
    /// the search's new initial map, its report (its `seconds` those of both searches) and
    /// the seconds of the second search. `None` decision when the rule is off, the search is
    /// off or it ran its own reverse stage already.
    ///
    /// # Errors
    /// [`PipelineError::Fmap`] for an invalid rule ([`crate::ReverseRule::check`]). A failure
    /// of the search run again is not one: the forward choice stays and
    /// [`crate::ReverseChoice::error`] says why.
    #[allow(clippy::type_complexity)]
    fn reverse_rule(
        &mut self,
        report: &fmap::search::SearchReport,
        map: &[u32],
        matches: &[(u32, u32)],
    ) -> Result<(
        Option<crate::ReverseChoice>,
        Option<(FunctionalMap, fmap::search::SearchReport, f64)>,
    )> {
        let Some(rule) = self.opts.reverse_search else {
            return Ok((None, None));
        };
        rule.check()
            .map_err(|e| PipelineError::from(FmapError::InvalidArgument(e)))?;
        if !self.opts.reverse_rule_applies() || report.reverse.is_some() {
            return Ok((None, None));
        }
        let mut choice = crate::ReverseChoice {
            rule,
            margin: report.margin,
            disagreement: None,
            ran: false,
            changed: false,
            error: None,
        };
        if !report.margin.is_some_and(|m| m < rule.max_margin) {
            return Ok((Some(choice), None));
        }
        // descriptors that do not vary have no agreement to measure (NaN): no reverse then
        let d = crate::descriptor_disagreement(self.src, self.tgt, map).unwrap_or(f64::NAN);
        choice.disagreement = Some(d);
        // NaN is not above the threshold
        if d.partial_cmp(&rule.min_disagreement) != Some(std::cmp::Ordering::Greater) {
            return Ok((Some(choice), None));
        }
        let mut opts = self.opts.fmap.clone();
        if let Some(so) = opts.search.as_mut() {
            so.reverse_margin = rule.max_margin;
        }
        let t = Instant::now();
        let rerun = fmap::initial_fmap_searched(
            self.src,
            self.tgt,
            InitialSolve::ZoomOutStart,
            matches,
            &opts,
        );
        let secs = t.elapsed().as_secs_f64();
        self.computed += secs;
        // a reverse search that fails (e.g. a reverse-only setting of the user's that the
        // forward search never read) leaves the forward choice, with the reason
        let (initial, new_report) = match rerun {
            Ok((initial, _, Some(r))) => (initial, r),
            Ok((_, _, None)) => return Ok((Some(choice), None)),
            Err(e) => {
                choice.error = Some(e.to_string());
                return Ok((Some(choice), None));
            }
        };
        choice.ran = true;
        choice.changed = new_report.winner != report.winner;
        // the report's seconds: both searches
        let mut new_report = new_report;
        new_report.seconds += report.seconds;
        Ok((Some(choice), Some((initial, new_report, secs))))
    }

    /// The run the spatial map starts from: the method of [`Options::spatial_init`], and for
    /// ZoomOut its continuation to [`Options::spatial_zoomout_k`]; a failure of either is an
    /// [`PipelineError::Initialization`](crate::PipelineError::Initialization).
    pub(crate) fn spatial_start(&mut self) -> Result<MethodRun> {
        let m = self.opts.spatial_init.0;
        if self.opts.spatial_zoomout_step == Some(0) {
            return Err(PipelineError::Initialization(Arc::new(
                FmapError::InvalidArgument("spatial_zoomout_step must be ≥ 1".into()),
            )));
        }
        // ZoomOut continued from k_final to k in its own step is the same iteration as ZoomOut
        // run to k: when the `zoomout` method is not run on the pair as well and the
        // continuation keeps ZoomOut's step, run ZoomOut to k at once (the point map at
        // k_final, which no one asked for, is not computed; on the sub-sampled path neither
        // are the samples twice)
        let k = self
            .opts
            .spatial_zoomout_k
            .min(self.src.basis.k())
            .min(self.tgt.basis.k());
        let have_zoomout = self
            .spectral
            .iter()
            .any(|(key, _)| *key == (fmap::Method::ZoomOut, None));
        let step = self.opts.continuation_step();
        // a descriptor guide of the user's own is scaled by the size each ZoomOut call ends at
        // (fmap::DescriptorGuide): ZoomOut to k at once would scale it otherwise than the
        // k_final run continued, so the start is always the continued run then
        // the same when the guide is decided from the k_final run's map
        // and when the adaptive reverse search may decide from the k_final run's map
        let same_step = step == self.opts.fmap.zoomout.step
            && self.opts.fmap.zoomout.descriptor_guide.is_none()
            && !self.opts.adaptive_guide()
            && !self.opts.reverse_rule_applies();
        let start = if m == fmap::Method::ZoomOut
            && !have_zoomout
            && !self.zoomout_wanted
            && same_step
            && k > self.opts.fmap.zoomout.k_final
        {
            self.spectral_to(m, Some(k))
        } else {
            self.spectral(m).and_then(|init| {
                if m == fmap::Method::ZoomOut {
                    let (opts, choice) = self.guide_for(&init);
                    let mut run = continue_zoomout(
                        self.src,
                        self.tgt,
                        &init,
                        opts.spatial_zoomout_k,
                        &opts.continuation_options(&init),
                    )?;
                    run.descriptor_guide = choice;
                    Ok(run)
                } else {
                    Ok(init)
                }
            })
        };
        start.map_err(|e| match e {
            PipelineError::Fmap(e) => PipelineError::Initialization(e),
            e => e,
        })
    }

    /// The options the start continues the ZoomOut run `init` with: these options, or, when
    /// the guide is decided pair by pair ([`Options::adaptive_guide`]) and the descriptors
    /// disagree under `init`'s map by more than the threshold, these with the guide off; with
    /// the choice made. O((n + m) q).
    fn guide_for(
        &self,
        init: &MethodRun,
    ) -> (std::borrow::Cow<'a, Options>, Option<crate::GuideChoice>) {
        let (Some(max), true) = (
            self.opts.spatial_zoomout_guide_max_disagreement,
            self.opts.adaptive_guide(),
        ) else {
            return (std::borrow::Cow::Borrowed(self.opts), None);
        };
        // descriptors that do not vary have no agreement to measure (NaN): unguided then
        let disagreement = crate::descriptor_disagreement(self.src, self.tgt, &init.vertex_map)
            .unwrap_or(f64::NAN);
        // NaN compares false: a NaN threshold or disagreement guides nothing
        let guided = disagreement <= max;
        let weight = if guided {
            self.opts.spatial_zoomout_descriptors
        } else {
            0.0
        };
        let choice = crate::GuideChoice {
            disagreement,
            max_disagreement: max,
            weight,
        };
        let opts = if guided {
            std::borrow::Cow::Borrowed(self.opts)
        } else {
            let mut o = self.opts.clone();
            o.spatial_zoomout_descriptors = 0.0;
            std::borrow::Cow::Owned(o)
        };
        (opts, Some(choice))
    }

    pub(crate) fn run(
        &mut self,
        method: Method,
        progress: Option<Progress<'_>>,
    ) -> Result<MethodRun> {
        match method {
            Method::Spatial => {
                let init = self.spatial_start()?;
                spatial_from(
                    self.src,
                    self.tgt,
                    &init,
                    &self.opts.fmap,
                    &self.opts.spatial,
                    progress,
                )
            }
            m => self.spectral(m.spectral()),
        }
    }
}
