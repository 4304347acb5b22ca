//! The PCA9685 16-channel PWM board (NXP; the board of the LucidGloves
//! force-feedback servos) over any `embedded-hal` 1.0 I²C bus: a Linux
//! I²C device on a single-board computer, or a microcontroller's bus.
//!
//! Every pulse goes through per-channel limits in microseconds, so a
//! servo is never driven past its travel whatever it is asked.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;

const MODE1: u8 = 0x00;
const LED0_ON_L: u8 = 0x06;
const PRE_SCALE: u8 = 0xFE;
const MODE1_RESTART: u8 = 0x80;
const MODE1_AUTO_INCREMENT: u8 = 0x20;
const MODE1_SLEEP: u8 = 0x10;
/// The internal oscillator, hertz.
const OSCILLATOR_HZ: u32 = 25_000_000;

/// Channels on one board.
pub const CHANNELS: usize = 16;

/// What went wrong talking to the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pca9685Error<E> {
    /// The I²C bus failed.
    Bus(E),
    /// A channel beyond 15.
    Channel(usize),
    /// A PWM frequency the prescaler cannot make (24 to 1526 Hz).
    Frequency(u32),
    /// Limits with `min > max` or a maximum of a whole period or more.
    Limits {
        /// The lower limit, microseconds.
        min_us: u16,
        /// The upper limit, microseconds.
        max_us: u16,
    },
}

impl<E: core::fmt::Debug> core::fmt::Display for Pca9685Error<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Pca9685Error::Bus(e) => write!(f, "I2C bus error: {e:?}"),
            Pca9685Error::Channel(c) => write!(f, "channel {c} does not exist (0 to 15)"),
            Pca9685Error::Frequency(hz) => {
                write!(f, "PWM frequency {hz} Hz outside 24 to 1526 Hz")
            }
            Pca9685Error::Limits { min_us, max_us } => write!(
                f,
                "pulse limits {min_us}..{max_us} us: need min <= max < one period"
            ),
        }
    }
}

/// A PCA9685 driving servos.
#[derive(Debug)]
pub struct Pca9685<I2C> {
    i2c: I2C,
    address: u8,
    prescale: u8,
    limits: [(u16, u16); CHANNELS],
}

impl<I2C: I2c> Pca9685<I2C> {
    /// The address with every address pin low.
    pub const DEFAULT_ADDRESS: u8 = 0x40;

    /// A board at `address` making `frequency_hz` (50 for hobby servos),
    /// every channel limited to `limits_us` (inclusive, microseconds).
    /// Nothing is sent until [`init`](Self::init).
    ///
    /// # Errors
    ///
    /// [`Pca9685Error::Frequency`] outside 24–1526 Hz,
    /// [`Pca9685Error::Limits`] for limits that are not `min ≤ max <`
    /// one period.
    pub fn new(
        i2c: I2C,
        address: u8,
        frequency_hz: u32,
        limits_us: (u16, u16),
    ) -> Result<Self, Pca9685Error<I2C::Error>> {
        // prescale = round(f_osc / (4096 f)) − 1, which must lie in 3..=255.
        let prescale = frequency_hz
            .checked_mul(4096)
            .filter(|&d| d > 0)
            .map(|d| (OSCILLATOR_HZ + d / 2) / d)
            .and_then(|p| p.checked_sub(1))
            .filter(|p| (3..=255).contains(p))
            .ok_or(Pca9685Error::Frequency(frequency_hz))? as u8;
        let mut board = Self {
            i2c,
            address,
            prescale,
            limits: [(0, 0); CHANNELS],
        };
        for channel in 0..CHANNELS {
            board.set_limits(channel, limits_us)?;
        }
        Ok(board)
    }

    /// The prescaler value written at [`init`](Self::init).
    pub const fn prescale(&self) -> u8 {
        self.prescale
    }

    /// One PWM period, microseconds (from the prescaler actually used).
    pub fn period_us(&self) -> u32 {
        (u32::from(self.prescale) + 1) * 4096 / (OSCILLATOR_HZ / 1_000_000)
    }

    /// Limits one channel's pulses to `limits_us` (inclusive).
    ///
    /// # Errors
    ///
    /// [`Pca9685Error::Channel`], [`Pca9685Error::Limits`].
    pub fn set_limits(
        &mut self,
        channel: usize,
        (min_us, max_us): (u16, u16),
    ) -> Result<(), Pca9685Error<I2C::Error>> {
        if min_us > max_us || u32::from(max_us) >= self.period_us() {
            return Err(Pca9685Error::Limits { min_us, max_us });
        }
        *self
            .limits
            .get_mut(channel)
            .ok_or(Pca9685Error::Channel(channel))? = (min_us, max_us);
        Ok(())
    }

    /// Wakes the board at the set frequency: sleep, write the prescaler,
    /// wake with register auto-increment, wait the oscillator's 500 µs,
    /// restart the PWM.
    ///
    /// # Errors
    ///
    /// [`Pca9685Error::Bus`].
    pub fn init(&mut self, delay: &mut impl DelayNs) -> Result<(), Pca9685Error<I2C::Error>> {
        self.write(&[MODE1, MODE1_SLEEP | MODE1_AUTO_INCREMENT])?;
        self.write(&[PRE_SCALE, self.prescale])?;
        self.write(&[MODE1, MODE1_AUTO_INCREMENT])?;
        delay.delay_us(500);
        self.write(&[MODE1, MODE1_RESTART | MODE1_AUTO_INCREMENT])
    }

    /// The on-board counts (of 4096 per period) of a pulse, after the
    /// channel's limits; also whether the limits changed it.
    fn counts(&self, channel: usize, pulse_us: u16) -> (u16, bool) {
        let (lo, hi) = self.limits[channel];
        let clamped = pulse_us.clamp(lo, hi);
        // counts = µs · 4096 / period = µs · 25 / (prescale + 1), rounded;
        // below 4096 because the limits are below one period.
        let div = u32::from(self.prescale) + 1;
        let counts = (u32::from(clamped) * 25 + div / 2) / div;
        (counts.min(4095) as u16, clamped != pulse_us)
    }

    /// Sets channels `0..pulses_us.len()` in one I²C write, each pulse
    /// clamped to its channel's limits; returns how many were clamped.
    ///
    /// # Errors
    ///
    /// [`Pca9685Error::Channel`] for more than 16 pulses (nothing is
    /// sent), [`Pca9685Error::Bus`].
    pub fn set_pulses_us(&mut self, pulses_us: &[u16]) -> Result<usize, Pca9685Error<I2C::Error>> {
        if pulses_us.len() > CHANNELS {
            return Err(Pca9685Error::Channel(pulses_us.len() - 1));
        }
        let mut buf = [0u8; 1 + 4 * CHANNELS];
        buf[0] = LED0_ON_L;
        let mut clamped = 0;
        for (channel, &p) in pulses_us.iter().enumerate() {
            let (off, changed) = self.counts(channel, p);
            clamped += usize::from(changed);
            // ON at count 0, OFF at `off`: little-endian registers.
            let [lo, hi] = off.to_le_bytes();
            buf[1 + 4 * channel..5 + 4 * channel].copy_from_slice(&[0, 0, lo, hi]);
        }
        self.write(&buf[..1 + 4 * pulses_us.len()])?;
        Ok(clamped)
    }

    /// Sets one channel's pulse, clamped to its limits; returns whether
    /// it was clamped.
    ///
    /// # Errors
    ///
    /// [`Pca9685Error::Channel`], [`Pca9685Error::Bus`].
    pub fn set_pulse_us(
        &mut self,
        channel: usize,
        pulse_us: u16,
    ) -> Result<bool, Pca9685Error<I2C::Error>> {
        if channel >= CHANNELS {
            return Err(Pca9685Error::Channel(channel));
        }
        let (off, changed) = self.counts(channel, pulse_us);
        let [lo, hi] = off.to_le_bytes();
        self.write(&[LED0_ON_L + 4 * channel as u8, 0, 0, lo, hi])?;
        Ok(changed)
    }

    /// The bus back.
    pub fn release(self) -> I2C {
        self.i2c
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), Pca9685Error<I2C::Error>> {
        self.i2c
            .write(self.address, bytes)
            .map_err(Pca9685Error::Bus)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal_mock::eh1::delay::NoopDelay;
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction};

    const ADDR: u8 = Pca9685::<Mock>::DEFAULT_ADDRESS;

    #[test]
    fn init_writes_the_50_hz_prescaler_and_restarts() {
        let expected = [
            Transaction::write(ADDR, vec![0x00, 0x30]),
            // 25 MHz / (4096 · 50 Hz) = 122.07 → 122 − 1 = 121 (datasheet 7.3.5).
            Transaction::write(ADDR, vec![0xFE, 121]),
            Transaction::write(ADDR, vec![0x00, 0x20]),
            Transaction::write(ADDR, vec![0x00, 0xA0]),
        ];
        let mut i2c = Mock::new(&expected);
        let mut board = Pca9685::new(i2c.clone(), ADDR, 50, (500, 2500)).unwrap();
        board.init(&mut NoopDelay::new()).unwrap();
        assert_eq!(board.period_us(), 19_988);
        i2c.done();
    }

    #[test]
    fn pulses_are_clamped_to_each_channels_limits() {
        // 1500 µs · 25 / 122 = 307.4 → 307 = 0x133; 2000 µs → 409.8 → 410 = 0x19A;
        // 3000 µs is clamped to 2000 µs; 100 µs to 1000 µs → 204.9 → 205 = 0xCD.
        let expected = [
            Transaction::write(
                ADDR,
                vec![0x06, 0, 0, 0x33, 0x01, 0, 0, 0x9A, 0x01, 0, 0, 0xCD, 0x00],
            ),
            Transaction::write(ADDR, vec![0x06 + 4 * 15, 0, 0, 0x9A, 0x01]),
        ];
        let mut i2c = Mock::new(&expected);
        let mut board = Pca9685::new(i2c.clone(), ADDR, 50, (1000, 2000)).unwrap();
        assert_eq!(board.set_pulses_us(&[1500, 3000, 100]).unwrap(), 2);
        assert!(board.set_pulse_us(15, u16::MAX).unwrap());
        assert_eq!(board.set_pulse_us(16, 1500), Err(Pca9685Error::Channel(16)));
        assert_eq!(
            board.set_pulses_us(&[1500; 17]),
            Err(Pca9685Error::Channel(16))
        );
        i2c.done();
    }

    #[test]
    fn refuses_impossible_settings() {
        let mut i2c = Mock::new(&[]);
        let new = |hz, limits| Pca9685::new(i2c.clone(), ADDR, hz, limits).map(|_| ());
        assert_eq!(new(10, (500, 2500)), Err(Pca9685Error::Frequency(10)));
        assert_eq!(new(2000, (500, 2500)), Err(Pca9685Error::Frequency(2000)));
        assert_eq!(
            new(u32::MAX, (500, 2500)),
            Err(Pca9685Error::Frequency(u32::MAX))
        );
        assert_eq!(new(0, (500, 2500)), Err(Pca9685Error::Frequency(0)));
        assert!(matches!(
            new(50, (2500, 500)),
            Err(Pca9685Error::Limits { .. })
        ));
        // At 1 kHz one period is 1 ms: a 2.5 ms pulse cannot be made.
        assert!(matches!(
            new(1000, (500, 2500)),
            Err(Pca9685Error::Limits { .. })
        ));
        i2c.done();
    }
}
