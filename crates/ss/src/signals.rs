//! Interconnection of named subsystems by named signals (python-control's `interconnect`).
//!
//! A plant blended from subsystems of different origin (elastic airframe modes, a
//! flight-mechanics block, servo actuators) is described by the subsystems and the signals that
//! join them, never by index bookkeeping. Each subsystem is a [`StateSpace`] with a name; its
//! channels are addressed as `sub.chan` (qualified) or `chan` (bare, when unambiguous).
//!
//! # Connection rules
//!
//! * **Implicit (by name)**: with [`ImplicitConnections::ByName`], an input whose channel name
//!   equals some output's channel name is driven by that output (gain 1), unless the input is the
//!   target of an explicit connection (explicit connections override implicit ones). Implicit
//!   connections never join a subsystem to itself: a plant's force input and motion output at
//!   one point often share a name (`strut1.top.axial`); a self-loop takes an explicit connection.
//! * **Explicit**: [`Connection`] `from = "sub.out"`, `to = "sub.in"` with a gain. A bare `to`
//!   name addresses every input with that channel name (fan-out).
//! * **Sums**: an input driven by more than one output is an error ([`SignalError::DrivenTwice`])
//!   unless it is listed in [`InterconnectSpec::sums`]: the drivers then add (each with its gain).
//! * **Quantities**: an output may only drive an input of the same [`crate::Quantity`]: a force
//!   never feeds an acceleration input. A change of quantity is a subsystem of its own (a static
//!   gain with the two quantities on its channels), so that it is explicit.
//! * **External channels**: inputs that nothing drives become the plant's inputs, one per channel
//!   name (inputs of several subsystems with the same name share one external input); outputs
//!   that drive nothing become the plant's outputs. Either list may be given instead
//!   ([`InterconnectSpec::inputs`], [`InterconnectSpec::outputs`]), in the order wanted: an
//!   external input may then also be a declared sum that is driven internally (a disturbance
//!   added to a connection); inputs left out of the list are held at zero.
//!
//! # Equations
//!
//! With all subsystems appended (`x = [x₁; …; x_k]`, `A = blkdiag(A_i)` and likewise `B`, `C`,
//! `D`; `u` all subsystem inputs, `y` all subsystem outputs), the connections are
//! `u = K y + E w` (K: connection gains, E: 0/1 map of the external inputs w). Then
//!
//! ```text
//! (I − K D) u = K C x + E w,   F = (I − K D)⁻¹
//! ẋ = (A + B F K C) x + B F E w
//! z = P (C + D F K C) x + P D F E w          (P selects the external outputs)
//! ```
//!
//! Without an algebraic loop `K D` is nilpotent and `F = I + KD + (KD)² + …` is a finite sum,
//! evaluated as such (no factorisation, so series connections come out exactly as the block
//! matrices). An **algebraic loop** is a cycle in the graph whose edges are the nonzero
//! feedthrough entries `D_sub[o, i]` (input i → output o of one subsystem) followed by a
//! connection (output o → another input). It is reported as [`SignalError::AlgebraicLoop`] naming
//! the signals of the cycle, unless [`AlgebraicLoopPolicy::SolveWellPosed`] is chosen: then the
//! loop is solved through `F` when `I − K D` is well conditioned (reciprocal condition ≥
//! [`crate::ILL_POSED_RCOND`]), and is [`SignalError::IllPosedLoop`] otherwise. The default
//! choice is left to the caller: the issue asks for loops to be detected and reported, and a
//! solved loop changes the meaning of every signal in it.

use crate::closure::ILL_POSED_RCOND;
use crate::{Channel, SsError, StateSpace};
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::DenseSolveCore;
use faer::{Accum, Mat, MatRef, Par};
use std::collections::HashMap;
use std::ops::Range;
use thiserror::Error;

/// A named subsystem of an interconnection.
#[derive(Debug, Clone)]
pub struct Subsystem {
    /// Unique name, non-empty, without white space or `.` (the separator of `sub.chan`).
    pub name: String,
    /// Its dynamics and channels.
    pub system: StateSpace,
}

impl Subsystem {
    /// A subsystem from a name and a plant.
    pub fn new(name: impl Into<String>, system: StateSpace) -> Self {
        Subsystem {
            name: name.into(),
            system,
        }
    }
}

/// An explicit connection: output `from` drives input `to` with `gain` (`u_to += gain · y_from`).
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// Output spec: `sub.out` or a bare output name that exists once.
    pub from: String,
    /// Input spec: `sub.in`, or a bare input name (every input with that name).
    pub to: String,
    /// Gain, dimensionless (the two channels carry the same quantity).
    pub gain: f64,
}

impl Connection {
    /// A unit-gain connection.
    pub fn new(from: impl Into<String>, to: impl Into<String>) -> Self {
        Connection {
            from: from.into(),
            to: to.into(),
            gain: 1.0,
        }
    }

    /// A connection with a gain.
    pub fn with_gain(from: impl Into<String>, to: impl Into<String>, gain: f64) -> Self {
        Connection {
            from: from.into(),
            to: to.into(),
            gain,
        }
    }
}

/// Whether outputs connect to inputs of the same channel name by themselves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImplicitConnections {
    /// An input is driven by every output with its channel name (unless explicitly connected).
    ByName,
    /// Only the explicit connections join subsystems.
    ExplicitOnly,
}

/// What to do with an algebraic loop (a cycle through feedthrough terms).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AlgebraicLoopPolicy {
    /// Report it as [`SignalError::AlgebraicLoop`].
    Reject,
    /// Solve it when `I − K D` is well conditioned; report [`SignalError::IllPosedLoop`] otherwise.
    SolveWellPosed,
}

/// Everything [`interconnect`] needs.
#[derive(Debug, Clone)]
pub struct InterconnectSpec {
    /// The subsystems, in the order their states are stacked.
    pub subsystems: Vec<Subsystem>,
    /// Explicit connections.
    pub connections: Vec<Connection>,
    /// Input specs declared as summing junctions (several drivers add).
    pub sums: Vec<String>,
    /// Whether equal names connect by themselves.
    pub implicit: ImplicitConnections,
    /// Algebraic-loop policy.
    pub algebraic_loops: AlgebraicLoopPolicy,
    /// External inputs in order (input specs); `None`: every undriven input, by channel name.
    pub inputs: Option<Vec<String>>,
    /// External outputs in order (output specs); `None`: every output that drives nothing.
    pub outputs: Option<Vec<String>>,
}

impl InterconnectSpec {
    /// A spec joining `subsystems` by name only, rejecting algebraic loops, with the default
    /// external channels.
    pub fn by_name(subsystems: Vec<Subsystem>) -> Self {
        InterconnectSpec {
            subsystems,
            connections: Vec::new(),
            sums: Vec::new(),
            implicit: ImplicitConnections::ByName,
            algebraic_loops: AlgebraicLoopPolicy::Reject,
            inputs: None,
            outputs: None,
        }
    }
}

/// One realised link `from → to` (qualified names).
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Driving output, `sub.out`.
    pub from: String,
    /// Driven input, `sub.in`.
    pub to: String,
    /// Gain.
    pub gain: f64,
    /// Whether it came from name matching.
    pub implicit: bool,
}

/// The result of [`interconnect`].
#[derive(Debug, Clone)]
pub struct Interconnected {
    /// The interconnected plant: external inputs and outputs as its channels.
    pub plant: StateSpace,
    /// The state range of each subsystem in `plant`, by subsystem name (stacking order).
    pub states: Vec<(String, Range<usize>)>,
    /// Every link made, explicit ones first.
    pub links: Vec<Link>,
    /// The algebraic loops that were solved (one cycle per loop found), as signal lists.
    pub solved_loops: Vec<Vec<String>>,
    /// For each external input, the qualified subsystem inputs it drives.
    pub input_map: Vec<(String, Vec<String>)>,
    /// For each external output, the qualified subsystem output it is.
    pub output_map: Vec<(String, String)>,
}

impl Interconnected {
    /// The state range of the subsystem `name`.
    pub fn states_of(&self, name: &str) -> Option<Range<usize>> {
        self.states
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, r)| r.clone())
    }
}

/// Errors of [`interconnect`]: each names the signals involved.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SignalError {
    /// A subsystem name is empty or contains white space or a dot.
    #[error(
        "subsystem name '{name}' is not valid: names are non-empty and have no white space or dots"
    )]
    BadSubsystemName {
        /// The name.
        name: String,
    },
    /// Two subsystems share a name.
    #[error("subsystem name '{name}' is used twice")]
    DuplicateSubsystem {
        /// The name.
        name: String,
    },
    /// A signal spec names nothing.
    #[error("{context}: no {kind} signal named '{spec}'")]
    UnknownSignal {
        /// `"input"` or `"output"`.
        kind: &'static str,
        /// The spec as given.
        spec: String,
        /// Where it was given (`"connection 2 (from)"`).
        context: String,
    },
    /// A bare name fits several channels, or the qualified and bare readings differ.
    #[error("{context}: {kind} signal '{spec}' is ambiguous, it could be any of {candidates:?}")]
    AmbiguousSignal {
        /// `"input"` or `"output"`.
        kind: &'static str,
        /// The spec as given.
        spec: String,
        /// The qualified names it could mean.
        candidates: Vec<String>,
        /// Where it was given.
        context: String,
    },
    /// An output of one quantity drives an input of another.
    #[error(
        "quantity mismatch: output '{from}' is {from_quantity} ({from_unit}) but input '{to}' expects {to_quantity} ({to_unit})"
    )]
    QuantityMismatch {
        /// Qualified output.
        from: String,
        /// Its quantity name.
        from_quantity: &'static str,
        /// Its unit.
        from_unit: &'static str,
        /// Qualified input.
        to: String,
        /// Its quantity name.
        to_quantity: &'static str,
        /// Its unit.
        to_unit: &'static str,
    },
    /// An input has several drivers and is not a declared sum.
    #[error(
        "input '{input}' is driven twice, by {drivers:?}: declare it as a sum if the signals are meant to add"
    )]
    DrivenTwice {
        /// Qualified input.
        input: String,
        /// Qualified outputs driving it.
        drivers: Vec<String>,
    },
    /// A cycle through feedthrough (D) terms.
    #[error("algebraic loop through {}", cycle_text(.signals))]
    AlgebraicLoop {
        /// The cycle, alternating `sub.in`, `sub.out`, …; the first entry closes it.
        signals: Vec<String>,
    },
    /// An algebraic loop that cannot be solved: `I − K D` is singular.
    #[error(
        "algebraic loop through {} is ill-posed: I - K D has reciprocal condition {rcond:.3e}",
        cycle_text(.signals)
    )]
    IllPosedLoop {
        /// The cycle found.
        signals: Vec<String>,
        /// Reciprocal 1-norm condition of `I − K D`.
        rcond: f64,
    },
    /// A listed external input is driven internally and is not a declared sum.
    #[error(
        "external input '{spec}' is already driven by {drivers:?}: declare it as a sum to add an external signal"
    )]
    DrivenExternal {
        /// The spec.
        spec: String,
        /// Its internal drivers.
        drivers: Vec<String>,
    },
    /// Two external channels would get the same name.
    #[error("external {kind} name '{name}' would be used twice (by '{first}' and '{second}')")]
    DuplicateExternal {
        /// `"input"` or `"output"`.
        kind: &'static str,
        /// The clashing channel name.
        name: String,
        /// The first qualified channel.
        first: String,
        /// The second.
        second: String,
    },
    /// A connection gain is not finite.
    #[error("connection '{from}' -> '{to}' has a non-finite gain {gain}")]
    BadGain {
        /// Spec of the output.
        from: String,
        /// Spec of the input.
        to: String,
        /// The gain.
        gain: f64,
    },
    /// An error of the state-space core while assembling.
    #[error(transparent)]
    Ss(#[from] SsError),
}

fn cycle_text(signals: &[String]) -> String {
    let mut s = signals.join(" -> ");
    if let Some(first) = signals.first() {
        s.push_str(" -> ");
        s.push_str(first);
    }
    s
}

/// Where each global input/output index lives.
struct Layout<'a> {
    subs: &'a [Subsystem],
    /// (subsystem, local index) of every global input.
    inputs: Vec<(usize, usize)>,
    /// (subsystem, local index) of every global output.
    outputs: Vec<(usize, usize)>,
    by_sub: HashMap<&'a str, usize>,
}

impl<'a> Layout<'a> {
    fn new(subs: &'a [Subsystem]) -> Result<Self, SignalError> {
        let mut by_sub = HashMap::new();
        for (k, s) in subs.iter().enumerate() {
            if s.name.is_empty() || s.name.chars().any(|c| c.is_whitespace() || c == '.') {
                return Err(SignalError::BadSubsystemName {
                    name: s.name.clone(),
                });
            }
            if by_sub.insert(s.name.as_str(), k).is_some() {
                return Err(SignalError::DuplicateSubsystem {
                    name: s.name.clone(),
                });
            }
        }
        let mut inputs = Vec::new();
        let mut outputs = Vec::new();
        for (k, s) in subs.iter().enumerate() {
            inputs.extend((0..s.system.n_inputs()).map(|i| (k, i)));
            outputs.extend((0..s.system.n_outputs()).map(|o| (k, o)));
        }
        Ok(Layout {
            subs,
            inputs,
            outputs,
            by_sub,
        })
    }

    fn input_chan(&self, g: usize) -> &Channel {
        let (k, i) = self.inputs[g];
        &self.subs[k].system.inputs()[i]
    }

    fn output_chan(&self, g: usize) -> &Channel {
        let (k, o) = self.outputs[g];
        &self.subs[k].system.outputs()[o]
    }

    fn input_name(&self, g: usize) -> String {
        format!(
            "{}.{}",
            self.subs[self.inputs[g].0].name,
            self.input_chan(g).name
        )
    }

    fn output_name(&self, g: usize) -> String {
        format!(
            "{}.{}",
            self.subs[self.outputs[g].0].name,
            self.output_chan(g).name
        )
    }

    /// Global indices a spec may mean: (qualified reading, bare reading).
    fn candidates(&self, spec: &str, outputs: bool) -> (Vec<usize>, Vec<usize>) {
        let list = if outputs { &self.outputs } else { &self.inputs };
        let chan = |g: usize| {
            if outputs {
                self.output_chan(g)
            } else {
                self.input_chan(g)
            }
        };
        let mut qualified = Vec::new();
        if let Some((sub, rest)) = spec.split_once('.')
            && let Some(&k) = self.by_sub.get(sub)
        {
            qualified.extend((0..list.len()).filter(|&g| list[g].0 == k && chan(g).name == rest));
        }
        let bare = (0..list.len()).filter(|&g| chan(g).name == spec).collect();
        (qualified, bare)
    }

    fn resolve_output(&self, spec: &str, context: &str) -> Result<usize, SignalError> {
        let (q, b) = self.candidates(spec, true);
        let mut all: Vec<usize> = q.into_iter().chain(b).collect();
        all.sort_unstable();
        all.dedup();
        match all.len() {
            0 => Err(SignalError::UnknownSignal {
                kind: "output",
                spec: spec.into(),
                context: context.into(),
            }),
            1 => Ok(all[0]),
            _ => Err(SignalError::AmbiguousSignal {
                kind: "output",
                spec: spec.into(),
                candidates: all.iter().map(|&g| self.output_name(g)).collect(),
                context: context.into(),
            }),
        }
    }

    fn resolve_inputs(&self, spec: &str, context: &str) -> Result<Vec<usize>, SignalError> {
        let (q, b) = self.candidates(spec, false);
        match (q.is_empty(), b.is_empty()) {
            (true, true) => Err(SignalError::UnknownSignal {
                kind: "input",
                spec: spec.into(),
                context: context.into(),
            }),
            (false, true) => Ok(q),
            (true, false) => Ok(b),
            (false, false) => {
                let mut all: Vec<usize> = q.into_iter().chain(b).collect();
                all.sort_unstable();
                all.dedup();
                Err(SignalError::AmbiguousSignal {
                    kind: "input",
                    spec: spec.into(),
                    candidates: all.iter().map(|&g| self.input_name(g)).collect(),
                    context: context.into(),
                })
            }
        }
    }

    fn check_quantity(&self, go: usize, gi: usize) -> Result<(), SignalError> {
        let (qo, qi) = (self.output_chan(go).quantity, self.input_chan(gi).quantity);
        if qo != qi {
            return Err(SignalError::QuantityMismatch {
                from: self.output_name(go),
                from_quantity: qo.name(),
                from_unit: qo.unit(),
                to: self.input_name(gi),
                to_quantity: qi.name(),
                to_unit: qi.unit(),
            });
        }
        Ok(())
    }
}

fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    out
}

/// Finds one cycle in the directed graph `adj` (node → successors), as a node list.
fn find_cycle(adj: &[Vec<usize>]) -> Option<Vec<usize>> {
    // Iterative depth-first search with colours: 0 unvisited, 1 on the stack, 2 done.
    let n = adj.len();
    let mut colour = vec![0u8; n];
    let mut parent = vec![usize::MAX; n];
    for start in 0..n {
        if colour[start] != 0 {
            continue;
        }
        let mut stack = vec![(start, 0usize)];
        colour[start] = 1;
        while let Some(&(v, next)) = stack.last() {
            if next < adj[v].len() {
                let w = adj[v][next];
                if let Some(top) = stack.last_mut() {
                    top.1 += 1;
                }
                match colour[w] {
                    0 => {
                        colour[w] = 1;
                        parent[w] = v;
                        stack.push((w, 0));
                    }
                    1 => {
                        // Back edge v → w: the cycle is w … v.
                        let mut cyc = vec![v];
                        let mut u = v;
                        while u != w {
                            u = parent[u];
                            cyc.push(u);
                        }
                        cyc.reverse();
                        return Some(cyc);
                    }
                    _ => {}
                }
            } else {
                colour[v] = 2;
                stack.pop();
            }
        }
    }
    None
}

/// Joins named subsystems by named signals (see the module documentation for the rules and the
/// equations).
///
/// The result's states are the subsystems' states stacked in the given order; its inputs and
/// outputs are the external channels with their bare channel names.
///
/// # Errors
/// [`SignalError::BadSubsystemName`], [`SignalError::DuplicateSubsystem`] for the subsystem
/// list; [`SignalError::UnknownSignal`], [`SignalError::AmbiguousSignal`] for a spec;
/// [`SignalError::QuantityMismatch`] for a link between different quantities;
/// [`SignalError::DrivenTwice`] for an input with several drivers that is not a declared sum;
/// [`SignalError::AlgebraicLoop`] or [`SignalError::IllPosedLoop`] for a feedthrough cycle;
/// [`SignalError::DrivenExternal`], [`SignalError::DuplicateExternal`] for the external lists;
/// [`SignalError::BadGain`] for a non-finite gain.
///
/// ```
/// use faer::mat;
/// use rotorvib_ss::signals::{interconnect, InterconnectSpec, Subsystem};
/// use rotorvib_ss::{Channel, Quantity, StateSpace};
/// // An actuator 1/(s + 10) commanding the force of a mass 1/s²-like plant, joined by the name "f".
/// let act = StateSpace::new(mat![[-10.0]], mat![[10.0]], mat![[1.0]], mat![[0.0]],
///     vec![Channel::new("cmd", Quantity::Signal)], vec![Channel::new("f", Quantity::Force)]).unwrap();
/// let body = StateSpace::new(mat![[0.0, 1.0], [0.0, 0.0]], mat![[0.0], [1.0]], mat![[1.0, 0.0]], mat![[0.0]],
///     vec![Channel::new("f", Quantity::Force)], vec![Channel::new("x", Quantity::Displacement)]).unwrap();
/// let ic = interconnect(&InterconnectSpec::by_name(vec![
///     Subsystem::new("act", act), Subsystem::new("body", body)])).unwrap();
/// assert_eq!(ic.plant.inputs()[0].name, "cmd");
/// assert_eq!(ic.plant.outputs()[0].name, "x");
/// assert_eq!(ic.plant.a()[(2, 0)], 1.0); // the force drives the body's velocity
/// ```
pub fn interconnect(spec: &InterconnectSpec) -> Result<Interconnected, SignalError> {
    let lay = Layout::new(&spec.subsystems)?;
    let (mu, py) = (lay.inputs.len(), lay.outputs.len());

    // Drivers of every global input: (global output, gain, implicit).
    let mut drivers: Vec<Vec<(usize, f64, bool)>> = vec![Vec::new(); mu];
    let mut explicit = vec![false; mu];
    for (c, conn) in spec.connections.iter().enumerate() {
        if !conn.gain.is_finite() {
            return Err(SignalError::BadGain {
                from: conn.from.clone(),
                to: conn.to.clone(),
                gain: conn.gain,
            });
        }
        let go = lay.resolve_output(&conn.from, &format!("connection {} (from)", c + 1))?;
        let gis = lay.resolve_inputs(&conn.to, &format!("connection {} (to)", c + 1))?;
        for gi in gis {
            lay.check_quantity(go, gi)?;
            drivers[gi].push((go, conn.gain, false));
            explicit[gi] = true;
        }
    }
    let mut summed = vec![false; mu];
    for (s, name) in spec.sums.iter().enumerate() {
        for gi in lay.resolve_inputs(name, &format!("sum {}", s + 1))? {
            summed[gi] = true;
        }
    }
    if spec.implicit == ImplicitConnections::ByName {
        for gi in 0..mu {
            if explicit[gi] {
                continue;
            }
            let name = &lay.input_chan(gi).name;
            let sub = lay.inputs[gi].0;
            for go in 0..py {
                // Never a self-connection: a plant's force input and motion output at one point
                // often share the name (`strut1.top.axial`).
                if lay.outputs[go].0 != sub && &lay.output_chan(go).name == name {
                    lay.check_quantity(go, gi)?;
                    drivers[gi].push((go, 1.0, true));
                }
            }
        }
    }
    for gi in 0..mu {
        if drivers[gi].len() > 1 && !summed[gi] {
            return Err(SignalError::DrivenTwice {
                input: lay.input_name(gi),
                drivers: drivers[gi].iter().map(|d| lay.output_name(d.0)).collect(),
            });
        }
    }

    // Connection matrix K (mu × py).
    let mut k = Mat::<f64>::zeros(mu, py);
    let mut links = Vec::new();
    let mut used_output = vec![false; py];
    for implicit_pass in [false, true] {
        for gi in 0..mu {
            for &(go, g, imp) in &drivers[gi] {
                if imp != implicit_pass {
                    continue;
                }
                k[(gi, go)] += g;
                used_output[go] = true;
                links.push(Link {
                    from: lay.output_name(go),
                    to: lay.input_name(gi),
                    gain: g,
                    implicit: imp,
                });
            }
        }
    }

    // External inputs: E (mu × nw).
    let mut ext_in: Vec<(Channel, Vec<usize>, String)> = Vec::new();
    match &spec.inputs {
        Some(list) => {
            for (e, s) in list.iter().enumerate() {
                let gis = lay.resolve_inputs(s, &format!("external input {}", e + 1))?;
                for &gi in &gis {
                    if !drivers[gi].is_empty() && !summed[gi] {
                        return Err(SignalError::DrivenExternal {
                            spec: s.clone(),
                            drivers: drivers[gi].iter().map(|d| lay.output_name(d.0)).collect(),
                        });
                    }
                }
                let chan = lay.input_chan(gis[0]).clone();
                for &gi in &gis[1..] {
                    let q = lay.input_chan(gi).quantity;
                    if q != chan.quantity {
                        return Err(SignalError::QuantityMismatch {
                            from: lay.input_name(gis[0]),
                            from_quantity: chan.quantity.name(),
                            from_unit: chan.quantity.unit(),
                            to: lay.input_name(gi),
                            to_quantity: q.name(),
                            to_unit: q.unit(),
                        });
                    }
                }
                if let Some(prev) = ext_in.iter().find(|(c, _, _)| c.name == chan.name) {
                    return Err(SignalError::DuplicateExternal {
                        kind: "input",
                        name: chan.name.clone(),
                        first: prev.2.clone(),
                        second: lay.input_name(gis[0]),
                    });
                }
                ext_in.push((chan, gis.clone(), lay.input_name(gis[0])));
            }
        }
        None => {
            for gi in 0..mu {
                if !drivers[gi].is_empty() {
                    continue;
                }
                let chan = lay.input_chan(gi).clone();
                if let Some(entry) = ext_in.iter_mut().find(|(c, _, _)| c.name == chan.name) {
                    if entry.0.quantity != chan.quantity {
                        return Err(SignalError::QuantityMismatch {
                            from: entry.2.clone(),
                            from_quantity: entry.0.quantity.name(),
                            from_unit: entry.0.quantity.unit(),
                            to: lay.input_name(gi),
                            to_quantity: chan.quantity.name(),
                            to_unit: chan.quantity.unit(),
                        });
                    }
                    entry.1.push(gi);
                } else {
                    ext_in.push((chan, vec![gi], lay.input_name(gi)));
                }
            }
        }
    }
    let nw = ext_in.len();
    let mut e = Mat::<f64>::zeros(mu, nw);
    for (j, (_, gis, _)) in ext_in.iter().enumerate() {
        for &gi in gis {
            e[(gi, j)] = 1.0;
        }
    }

    // External outputs: selection P.
    let mut ext_out: Vec<usize> = Vec::new();
    match &spec.outputs {
        Some(list) => {
            for (o, s) in list.iter().enumerate() {
                ext_out.push(lay.resolve_output(s, &format!("external output {}", o + 1))?);
            }
        }
        None => ext_out.extend((0..py).filter(|&go| !used_output[go])),
    }
    for (a, &ga) in ext_out.iter().enumerate() {
        for &gb in &ext_out[a + 1..] {
            if lay.output_chan(ga).name == lay.output_chan(gb).name {
                return Err(SignalError::DuplicateExternal {
                    kind: "output",
                    name: lay.output_chan(ga).name.clone(),
                    first: lay.output_name(ga),
                    second: lay.output_name(gb),
                });
            }
        }
    }

    // Appended system.
    let n: usize = spec.subsystems.iter().map(|s| s.system.n_states()).sum();
    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = Mat::<f64>::zeros(n, mu);
    let mut c = Mat::<f64>::zeros(py, n);
    let mut d = Mat::<f64>::zeros(py, mu);
    let mut states = Vec::new();
    let (mut xs, mut us, mut ys) = (0, 0, 0);
    for s in &spec.subsystems {
        let sys = &s.system;
        let (ns, ms, ps) = (sys.n_states(), sys.n_inputs(), sys.n_outputs());
        a.as_mut()
            .submatrix_mut(xs, xs, ns, ns)
            .copy_from(sys.a().as_ref());
        b.as_mut()
            .submatrix_mut(xs, us, ns, ms)
            .copy_from(sys.b().as_ref());
        c.as_mut()
            .submatrix_mut(ys, xs, ps, ns)
            .copy_from(sys.c().as_ref());
        d.as_mut()
            .submatrix_mut(ys, us, ps, ms)
            .copy_from(sys.d().as_ref());
        states.push((s.name.clone(), xs..xs + ns));
        xs += ns;
        us += ms;
        ys += ps;
    }

    // Algebraic loops: edge gi → gj when D[o, gi] ≠ 0 (same subsystem) and K[gj, o] ≠ 0.
    let mut adj = vec![Vec::new(); mu];
    let mut via = HashMap::new();
    for gi in 0..mu {
        for go in 0..py {
            if d[(go, gi)] == 0.0 {
                continue;
            }
            for gj in 0..mu {
                if k[(gj, go)] != 0.0 && !adj[gi].contains(&gj) {
                    adj[gi].push(gj);
                    via.insert((gi, gj), go);
                }
            }
        }
    }
    let kd = mul(k.as_ref(), d.as_ref());
    let mut solved_loops = Vec::new();
    let f = match find_cycle(&adj) {
        None => {
            // K D is nilpotent: F = Σ (KD)^j, a finite sum.
            let mut f = Mat::<f64>::identity(mu, mu);
            let mut term = Mat::<f64>::identity(mu, mu);
            for _ in 0..mu {
                term = mul(kd.as_ref(), term.as_ref());
                if (0..mu).all(|j| (0..mu).all(|i| term[(i, j)] == 0.0)) {
                    break;
                }
                f += &term;
            }
            f
        }
        Some(cyc) => {
            let mut signals = Vec::new();
            for (idx, &gi) in cyc.iter().enumerate() {
                let gj = cyc[(idx + 1) % cyc.len()];
                signals.push(lay.input_name(gi));
                signals.push(lay.output_name(via[&(gi, gj)]));
            }
            if spec.algebraic_loops == AlgebraicLoopPolicy::Reject {
                return Err(SignalError::AlgebraicLoop { signals });
            }
            let m = Mat::<f64>::from_fn(mu, mu, |i, j| f64::from(i == j) - kd[(i, j)]);
            let rcond = rcond_real(m.as_ref());
            if rcond < ILL_POSED_RCOND {
                return Err(SignalError::IllPosedLoop { signals, rcond });
            }
            solved_loops.push(signals);
            m.partial_piv_lu().inverse()
        }
    };

    let fkc = mul(mul(f.as_ref(), k.as_ref()).as_ref(), c.as_ref());
    let fe = mul(f.as_ref(), e.as_ref());
    let a_cl = &a + mul(b.as_ref(), fkc.as_ref());
    let b_cl = mul(b.as_ref(), fe.as_ref());
    let c_full = &c + mul(d.as_ref(), fkc.as_ref());
    let d_full = mul(d.as_ref(), fe.as_ref());
    let nz = ext_out.len();
    let c_cl = Mat::<f64>::from_fn(nz, n, |i, j| c_full[(ext_out[i], j)]);
    let d_cl = Mat::<f64>::from_fn(nz, nw, |i, j| d_full[(ext_out[i], j)]);
    let input_map = ext_in
        .iter()
        .map(|(ch, gis, _)| {
            (
                ch.name.clone(),
                gis.iter().map(|&g| lay.input_name(g)).collect(),
            )
        })
        .collect();
    let output_map = ext_out
        .iter()
        .map(|&g| (lay.output_chan(g).name.clone(), lay.output_name(g)))
        .collect();
    let plant = StateSpace::new(
        a_cl,
        b_cl,
        c_cl,
        d_cl,
        ext_in.into_iter().map(|(ch, _, _)| ch).collect(),
        ext_out
            .iter()
            .map(|&g| lay.output_chan(g).clone())
            .collect(),
    )?;
    Ok(Interconnected {
        plant,
        states,
        links,
        solved_loops,
        input_map,
        output_map,
    })
}

/// Reciprocal 1-norm condition number of a small real matrix (explicit inverse).
fn rcond_real(m: MatRef<'_, f64>) -> f64 {
    let n = m.nrows();
    if n == 0 {
        return 1.0;
    }
    let inv = m.partial_piv_lu().inverse();
    let n1 = |x: MatRef<'_, f64>| {
        (0..n)
            .map(|j| (0..n).map(|i| x[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let r = 1.0 / (n1(m) * n1(inv.as_ref()));
    if r.is_finite() { r } else { 0.0 }
}
