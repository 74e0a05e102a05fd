//! Footprint of a dense WFA with 8 states and 4 events (f32, full matrices).
#![no_std]
#![no_main]

#[cortex_m_rt::entry]
fn main() -> ! {
    tp2p_embedded_tests::dense_program::<8>()
}
