# Shared by scripts/*: toolchain checks and installs. Every install says what it installs.
# The AVR build needs a nightly (avr-none has no prebuilt core): the one pinned in
# boards/atmega128/rust-toolchain.toml, used for that build only.
AVR_TOOLCHAIN=$(sed -n 's/^channel = "\(.*\)"/\1/p' boards/atmega128/rust-toolchain.toml)
AVR_RUSTFLAGS="-C target-cpu=atmega128"

step() { printf '\n==> %s\n' "$*"; }

ensure_host_tools() {
  command -v cargo >/dev/null || { echo "cargo not found: install Rust with rustup" >&2; exit 1; }
  # gaits/to_rust.py formats the compiled-in gait with rustfmt and reads TOML with tomllib.
  if ! command -v rustfmt >/dev/null; then
    step "installing rustup component rustfmt"
    rustup component add rustfmt
  fi
  python3 -c 'import tomllib' 2>/dev/null \
    || { echo "python3 3.11 or newer (tomllib) not found: install it (Debian: python3)" >&2; exit 1; }
}

ensure_thumb_target() {
  if ! rustup target list --installed | grep -qx thumbv7m-none-eabi; then
    step "installing rustup target thumbv7m-none-eabi"
    rustup target add thumbv7m-none-eabi
  fi
}

ensure_avr_toolchain() {
  if ! rustc +"$AVR_TOOLCHAIN" -V >/dev/null 2>&1; then
    step "installing rust toolchain $AVR_TOOLCHAIN (minimal, rust-src) for the avr-none build"
    rustup toolchain install "$AVR_TOOLCHAIN" --profile minimal --component rust-src
  fi
  if ! rustup component list --toolchain "$AVR_TOOLCHAIN" --installed | grep -q '^rust-src'; then
    step "installing rust-src for $AVR_TOOLCHAIN"
    rustup component add rust-src --toolchain "$AVR_TOOLCHAIN"
  fi
}

build_avr_libs() {
  CARGO_TARGET_DIR=target/avr RUSTFLAGS="$AVR_RUSTFLAGS" \
    cargo +"$AVR_TOOLCHAIN" build --release -Zbuild-std=core --target avr-none \
      -p brail-protocol -p brail-firmware
}

# The HIL test drives `brail serve --pty` with the official ROBOTIS SDK (PyPI
# dynamixel-sdk, with pyserial) from a venv under target/. Installed when missing; a failed
# install fails the run (no silent skip). Without python3 the Rust test skips, saying so.
HIL_VENV=target/hil-venv
ensure_hil_python() {
  if ! command -v python3 >/dev/null; then
    echo "python3 not found: the ROBOTIS SDK test (hil-tests/tests/sdk.rs) will be skipped" >&2
    return 0
  fi
  if ! "$HIL_VENV/bin/python3" -c "import dynamixel_sdk, serial" >/dev/null 2>&1; then
    step "installing dynamixel-sdk and pyserial (PyPI) into $HIL_VENV for the SDK HIL test"
    python3 -m venv "$HIL_VENV"
    "$HIL_VENV/bin/python3" -m pip install --quiet --disable-pip-version-check dynamixel-sdk pyserial
    "$HIL_VENV/bin/python3" -c "import dynamixel_sdk, serial"
  fi
  export BRAIL_HIL_PYTHON="$PWD/$HIL_VENV/bin/python3"
}

# The ATmega128 image links with avr-gcc and avr-libc's float routines (Debian packages).
ensure_avr_gcc() {
  if ! command -v avr-gcc >/dev/null || [ ! -e /usr/lib/avr/lib/avr51/libm.a ]; then
    step "installing gcc-avr, avr-libc, binutils-avr (Debian) for the ATmega128 image"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gcc-avr avr-libc binutils-avr
  fi
}

# The emulators of the MCU-in-the-loop tests (hil-tests/tests/mcu.rs): simavr and its
# library (with libelf) for the ATmega128, QEMU for the Cortex-M3.
ensure_emulators() {
  local missing=()
  [ -e /usr/include/simavr/sim_avr.h ] || missing+=(simavr libsimavr-dev)
  [ -e /usr/include/libelf.h ] || [ -e /usr/include/gelf.h ] || missing+=(libelf-dev)
  command -v pkg-config >/dev/null || missing+=(pkg-config)
  command -v qemu-system-arm >/dev/null || missing+=(qemu-system-arm)
  command -v arm-none-eabi-size >/dev/null || missing+=(binutils-arm-none-eabi)
  if [ ${#missing[@]} -gt 0 ]; then
    step "installing ${missing[*]} (Debian) for the MCU-in-the-loop tests"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
  fi
}

# The simavr lockstep driver (tools/simavr/mil.c, docs/firmware.md §MCU-in-the-loop).
build_mil_driver() {
  mkdir -p target # a fresh checkout has none before its first cargo build
  gcc -O2 -Wall -Wextra -o target/mil tools/simavr/mil.c \
    -I/usr/include/simavr -lsimavr -lelf
  # The cycle counter, for the chip-against-host check of the synthetic image.
  build_simavr_tool cycles
}

# A simavr tool, tools/simavr/NAME.c → target/simavr/NAME, built unless newer than its
# sources (scripts/cycles: cycles, profile).
build_simavr_tool() {
  mkdir -p target/simavr
  if [ ! "target/simavr/$1" -nt "tools/simavr/$1.c" ] ||
    [ ! "target/simavr/$1" -nt tools/simavr/atmega128.h ]; then
    gcc -O2 "tools/simavr/$1.c" -I/usr/include/simavr -lsimavr -lelf -o "target/simavr/$1"
  fi
}

# The firmware images for both board classes (docs/firmware.md): ATmega128, and the STM32F103
# with its QEMU variant (text = flash, data + bss = static RAM; the stack is the rest).
build_board_images() {
  (cd boards/atmega128 && cargo build --release)
  avr-size boards/atmega128/target/avr-none/release/brail-board-atmega128.elf
  # Intel HEX for avrdude or the ROBOTIS bootloader (docs/firmware.md §10, "Flashing the
  # ATmega128"); hil-tests avr_image.rs checks it against the ELF.
  avr-objcopy -O ihex -R .eeprom boards/atmega128/target/avr-none/release/brail-board-atmega128.elf \
    boards/atmega128/target/avr-none/release/brail-board-atmega128.hex
  # The same firmware on synthetic readings, for the chip-against-host check; and the product
  # loop that tolerates overruns, for its stack through the whole jump (hil-tests mcu.rs).
  (cd boards/atmega128 && cargo build --release --features synthetic --target-dir target-synthetic)
  (cd boards/atmega128 && cargo build --release --features measure-paths --target-dir target-measure)
  # The product loop standing, without the jump: the standing periods' timing (mcu.rs).
  (cd boards/atmega128 && cargo build --release --features stand --target-dir target-stand)
  (cd boards/stm32f103 && cargo +stable build --release)
  # Its USART code and the loop on QEMU's stm32vldiscovery, for the MCU-in-the-loop
  # (boards/stm32f103/src/qemu.rs, hil-tests mcu.rs).
  (cd boards/stm32f103 && cargo +stable build --release --features qemu --target-dir target-qemu)
  # The product's other variants must keep building: the CM-530's pins, the image behind the
  # ROBOTIS bootloader, defmt logging (docs/firmware.md, "The STM32F103 image").
  local feature
  for feature in cm530 opencm-bootloader defmt; do
    (cd boards/stm32f103 && cargo +stable build --release --features "$feature" --target-dir target-variants)
  done
  arm-none-eabi-size boards/stm32f103/target/thumbv7m-none-eabi/release/brail-board-stm32f103
}
