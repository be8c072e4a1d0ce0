//! Scenarios built on the engine: grain packings, the settled regolith bed, the lander
//! touchdown, the exhaust plume on the bed. A scenario turns configuration into bodies and walls; the engine advances them.

pub mod bed;
pub mod landing;
pub mod packing;
pub mod plume_bed;
pub mod triaxial;
