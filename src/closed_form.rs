//! Closed-form capillary bridge models used by DEM codes (Willett, Rabinovich,
//! Lian/Willett rupture distances), as baselines against the exact engine.
