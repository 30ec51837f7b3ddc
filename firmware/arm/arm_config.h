/* Build-time configuration of the ATmega328P arm firmware (firmware/arm/main.c). Plain C with
 * constants only, so the emulation test (C++) includes it too and reads the same calibration the
 * firmware was built with.
 *
 * Pulse widths are in Timer1 ticks: 16 MHz / prescaler 8 = 0.5 µs per tick.
 * Joint values are in the set-point's micro-units (µrad for the rad joints of scara/fivebar). */
#ifndef DUCTUS_ARM_CONFIG_H
#define DUCTUS_ARM_CONFIG_H

#define ARM_TICKS_PER_US 2L
#define ARM_SERVO_PERIOD_US 20000L  /* 50 Hz: what hobby servos expect */
#define ARM_JOINTS 2
#define ARM_QUEUE_CAPACITY 72       /* set-points: 0.36 s at 200 Hz (the host leads by 0.25 s, plus the 50 ms start) */
#define ARM_START_DELAY_US 50000L   /* program clock starts this long after the first set-point (as SimArm) */
#define ARM_SILENCE_US 500000L      /* no byte for this long while running: safe stop (pen up, hold) */
#define ARM_EXECUTED_EVERY 5        /* executed-index report every 5 servo periods (10 Hz) */
#define ARM_FIRMWARE_NAME "ductus-arm-avr 0.1"

/* A servo's calibration: the pulse at two known joint values (the sign of the slope is the
 * direction) and the pulse limits it is never driven beyond. */
typedef struct arm_servo_cal {
    long a0;           /* joint value (micro-units) … */
    long p0;           /* … and its pulse (ticks) */
    long a1;
    long p1;
    long min_ticks;    /* limits */
    long max_ticks;
} arm_servo_cal;

/* Defaults for a 180° hobby servo (500 µs … 2500 µs): q1 0 rad → 500 µs, π rad → 2500 µs; q2 the same
 * range mounted the other way round (π rad → 500 µs), to exercise the direction. */
#define ARM_CAL_Q1 {0L, 1000L, 3141593L, 5000L, 1000L, 5000L}
#define ARM_CAL_Q2 {0L, 5000L, 3141593L, 1000L, 1000L, 5000L}
#define ARM_PULSE_MAX_TICKS 5000L /* the largest max_ticks above */
/* Where the joints stand before the first set-point: the scara preset's home (0, 150 mm). */
#define ARM_HOME_Q1 523599L
#define ARM_HOME_Q2 2094395L

/* Pen servo (third channel, software pulse timed by Timer2 at 8 µs per tick). */
#define ARM_PEN_UP_US 1000L
#define ARM_PEN_DOWN_US 1600L

#endif
