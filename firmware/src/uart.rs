//! The CMSDK APB UART of the MPS2 boards (UART0 of AN385/AN386 at 0x4000_4000), polled: the
//! HIL loop's serial link. Written at register level because the UART crates on crates.io
//! target vendor HALs (STM32, nRF, RP2040…), none this Arm reference design; what it needs is
//! four registers.

/// UART0's base address on MPS2-AN385/AN386.
const BASE: usize = 0x4000_4000;
const DATA: usize = BASE;
const STATE: usize = BASE + 0x04;
const CTRL: usize = BASE + 0x08;
const BAUDDIV: usize = BASE + 0x10;
/// STATE: transmit buffer full.
const TX_FULL: u32 = 1;
/// STATE: receive buffer full (a byte is waiting).
const RX_FULL: u32 = 2;

fn read(addr: usize) -> u32 {
    // SAFETY: `addr` is one of UART0's registers above, a valid, aligned MMIO word on this
    // board; volatile, so every access reaches the device; no Rust object lives there.
    unsafe { core::ptr::read_volatile(addr as *const u32) }
}

fn write(addr: usize, v: u32) {
    // SAFETY: as in `read`: a valid, aligned UART0 register; the write has no effect on
    // memory Rust owns.
    unsafe { core::ptr::write_volatile(addr as *mut u32, v) }
}

/// UART0, enabled.
pub struct Uart0;

impl Uart0 {
    /// Enables transmit and receive (the baud divider at 16, the smallest the UART accepts;
    /// the emulated link runs at the host's speed, a real one at its clock / 16).
    pub fn init() -> Uart0 {
        write(BAUDDIV, 16);
        write(CTRL, 0b11);
        Uart0
    }
}

impl crate::hil_loop::Link for Uart0 {
    fn put(&mut self, b: u8) {
        while read(STATE) & TX_FULL != 0 {}
        write(DATA, u32::from(b));
    }

    fn get(&mut self) -> u8 {
        while read(STATE) & RX_FULL == 0 {}
        (read(DATA) & 0xFF) as u8
    }
}
