//! The STM32F405's USART1 (PA9 TX, PA10 RX), the HIL link of the `board-f405` build, through
//! `stm32f4xx-hal` (clocks, pins, the USART; polled, no interrupts).
//!
//! The clock tree is the reset state, the 16 MHz internal oscillator alone (`RCC.constrain()`:
//! the HAL records those clocks and configures nothing), which every STM32F405 board runs on
//! out of reset and QEMU's `netduinoplus2` accepts (its RCC model is unimplemented: registers
//! read as zero, so a configuration that waits for the PLL or the HSE to lock would wait for
//! ever). `RCC.freeze(Config::hsi())` would set the same clocks, but links the HAL's PLL
//! search, whose `unwrap`s and divisions the compiler cannot remove: the panic-free link
//! refuses it. On a board, 115 200 baud from HSI is within the USART's tolerance; a flight
//! controller's own clock setup (HSE + PLL at 168 MHz) is its own, done before.

use crate::hil_loop::Link;
use stm32f4xx_hal::nb;
use stm32f4xx_hal::pac::{Peripherals, USART1};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::serial::Serial;

/// USART1 at 115 200 baud, 8N1, transmitter and receiver enabled.
pub struct Usart1(Serial<USART1, u8>);

impl Usart1 {
    /// Clocks, pins and USART1; `None` if the device peripherals were already taken or the
    /// HAL refuses the configuration (neither happens in this firmware: the caller halts).
    pub fn init() -> Option<Usart1> {
        let dp = Peripherals::take()?;
        let mut rcc = dp.RCC.constrain();
        let gpioa = dp.GPIOA.split(&mut rcc);
        let serial = dp
            .USART1
            .serial((gpioa.pa9, gpioa.pa10), 115_200.bps(), &mut rcc)
            .ok()?;
        Some(Usart1(serial))
    }
}

impl Link for Usart1 {
    fn put(&mut self, b: u8) {
        // A write reports only that the transmitter is busy (the HAL has no write error).
        while let Err(nb::Error::WouldBlock) = self.0.write(b) {}
    }

    fn get(&mut self) -> u8 {
        loop {
            match self.0.read() {
                Ok(b) => return b,
                // An overrun, framing or noise error loses this byte; the frame's CRC (or a
                // missing delimiter) makes the host ask again. Keep reading.
                Err(_) => continue,
            }
        }
    }
}
