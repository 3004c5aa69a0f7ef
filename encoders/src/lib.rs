//! spikelane-encoders: vehicle-state samples -> engine input events (direct, send-on-delta,
//! rate, latency, Gaussian population coding), each stating its cost in events.
//!
//! Not built yet: see issue "Encoders, SOP and energy profiling, sparsity validation".
