//! spikelane-engine: event queue, LIF populations, projections, event-driven and dense
//! (clock-driven) executors, NeuroBench-compatible operation counting and energy estimates.
//!
//! Not built yet: see issue "Event-driven LIF engine with operation counting and energy model".
