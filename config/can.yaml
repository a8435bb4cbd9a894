# CAN link to the Festo valve terminal of the Robotino XT trunk (read by
# bha_ros.can.settings.load_can_settings; see docs/hardware.md for bring-up).
# Physical values carry {value, unit, source}; every key is required, unknown keys are errors.

bus:
  # python-can interface: `socketcan` (Linux, PEAK PCAN-USB via the peak_usb driver) or
  # `pcan` (PEAK's own driver library). `virtual` runs against the in-process emulator.
  interface: socketcan
  # Interface channel: can0 for socketcan, PCAN_USBBUS1 for pcan.
  channel: can0
  # Bus bit rate. With socketcan the kernel sets it (`ip link set can0 type can bitrate ...`)
  # and python-can ignores this value; pcan uses it when opening the adapter.
  bitrate: {value: 1000000, unit: bit/s, source: "vendor daemon cbhad: CAN 2.0A at 1 Mbit/s"}
  # Standard (11-bit) id of every host-to-terminal request.
  request_id: 0x601
  # Standard id the terminal answers on. Not documented anywhere we could find (its firmware
  # accepts every id): null accepts a reply on any standard id except request_id. Set it once
  # `bha can monitor` has shown the id your terminal uses.
  reply_id: null

link:
  # Time to wait for the reply to a set/get/stop request before counting a time-out.
  reply_timeout: {value: 0.05, unit: s, source: "vendor daemon cbhad reply time-out"}
  # The same for `start closed loop`, for which the vendor daemon waits ten times longer.
  start_closed_loop_timeout: {value: 0.5, unit: s, source: "vendor daemon cbhad start time-out"}
  # Extra attempts after a time-out, an error reply or a corrupt reply (0..10), then the
  # request fails and the failure is reported.
  retries: 2

# Bit masks of the flags in the status byte of a status reply. The flags are documented,
# their bit positions are not: these are this project's assumption (the emulator uses them).
# Replace them with the real ones read off your terminal before relying on status.
status_bits:
  closed_loop_on: 0x01
  calibration_valid: 0x02
  pressure_in_tolerance: 0x04

# INSTALLATION-SPECIFIC: terminal channel (1..8) that feeds each bellows. This is one known
# installation's wiring (section 1 = base on channels 1-3, section 2 on 4-6, the horizontal
# rotation section on 7, the gripper's vertical rotation on 8); other arms are wired
# differently. Verify each channel with the arm lifted and one bellows pressurised at a time
# (docs/hardware.md) before running a controller. All six s*_b* names are required and each
# channel may appear once; rotation and gripper are optional, unmapped channels stay at 0 mbar
# (the gateway then refuses a set-point above 0 Pa on an unmapped rotation or gripper).
channel_map:
  s1_b1: 1
  s1_b2: 2
  s1_b3: 3
  s2_b1: 4
  s2_b2: 5
  s2_b3: 6
  rotation: 7
  gripper: 8
