# Parameters of the myrmex_sim `sim` node (see src/myrmex_sim/README.md for all of them).
/**:
  ros__parameters:
    physics_rate: 400          # Hz; a multiple of every output rate and of 1 / lockstep_period
    joint_state_rate: 100      # Hz
    imu_rate: 100              # Hz (imu/data_raw and imu/mag)
    ground_truth_rate: 100     # Hz
    contacts_rate: 100         # Hz
    clock_rate: 100            # Hz, plus every lockstep stop
    scenario: flat             # flat, platform6, platform3, blocks, table2_A..D, rough, step
    seed: 0
    gui: false                 # headless (pybullet DIRECT)
    real_time: true            # paced to the wall clock; false: free run (benchmarks)
    lockstep: false
    lockstep_period: 0.075     # s, the controller's period (the paper's T_s)
    lockstep_timeout: 1.0      # s of wall time per stop
    noise: true
    bus_emulation: false       # true: 72 ms HMI bus pass for commands and read-back
    servo_voltage: '7.4'       # HSR-5990TG datasheet figures at 7.4 V
