/* ductus arm firmware for the ATmega328P (Arduino Uno/Nano, 16 MHz): the device side of the framed
 * set-point protocol (firmware_link/src/framing.c, compiled unchanged for the AVR) over the UART at
 * 115200 baud, a set-point queue, joint interpolation at the 50 Hz servo update, and servo pulses:
 *   q1  OC1A = PB1 (Arduino D9)   Timer1 fast PWM, TOP = ICR1, 0.5 µs per tick
 *   q2  OC1B = PB2 (Arduino D10)  same timer, same period
 *   pen PD7 (Arduino D7)          raised at Timer1's overflow, lowered by Timer2's compare match
 * The pen sits on port D so that its software pulse never writes PORTB, whose joint pins belong to
 * the timer (simavr reports a PORTB write on every pin of the port, hardware-driven or not).
 * The pen needs only two positions, so 8 µs steps from Timer2 are plenty, and both joints keep the
 * timer with the fine resolution. See firmware/arm/README.md. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <stdint.h>

#include "arm_config.h"
#include "ductus/firmware_link/framing.h"

#define BAUD 115200UL
/* U2X: 16 MHz / (8 × 17) = 117647 baud, 2.1 % fast, inside the UART's tolerance. */
#define UBRR_VALUE ((uint16_t)(F_CPU / (8UL * BAUD) - 1UL))
#define SERVO_TOP ((uint16_t)(ARM_SERVO_PERIOD_US * ARM_TICKS_PER_US - 1L))
#define PULSE_END_TICKS (ARM_PULSE_MAX_TICKS + 100L) /* every joint pulse of a period is over by then */

/* --- UART: interrupt-driven rings (sizes are powers of two) ----------------------------------- */
#define RX_SIZE 64u
#define TX_SIZE 64u
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail, rx_overruns;
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;

ISR(USART_RX_vect) {
    const uint8_t b = UDR0;
    const uint8_t next = (uint8_t)((rx_head + 1u) & (RX_SIZE - 1u));
    if (next == rx_tail) {
        rx_overruns++; /* lost: the protocol's CRC and go-back-N recover it */
        return;
    }
    rx_buf[rx_head] = b;
    rx_head = next;
}

ISR(USART_UDRE_vect) {
    if (tx_head == tx_tail) {
        UCSR0B = (uint8_t)(UCSR0B & ~(1u << UDRIE0));
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (uint8_t)((tx_tail + 1u) & (TX_SIZE - 1u));
}

static void uart_write(const uint8_t* p, size_t n) {
    for (size_t i = 0; i < n; ++i) {
        const uint8_t next = (uint8_t)((tx_head + 1u) & (TX_SIZE - 1u));
        while (next == tx_tail) {
        } /* replies are a fifth of the incoming bytes: the ring drains faster than it fills */
        tx_buf[tx_head] = p[i];
        tx_head = next;
        UCSR0B = (uint8_t)(UCSR0B | (1u << UDRIE0));
    }
}

static void send_report(const uint8_t* payload, size_t n, uint8_t seq) {
    uint8_t frame[DL_MAX_FRAME];
    const size_t len = dl_encode(seq, payload, n, frame, sizeof frame);
    uart_write(frame, len);
}

/* --- Clock: Timer1 overflows count servo periods ------------------------------------------------ */
static volatile uint32_t periods; /* Timer1 overflows since boot */
static volatile uint8_t pen_ticks; /* Timer2 ticks of the pen pulse starting at the next overflow */

ISR(TIMER1_OVF_vect) {
    periods++;
    /* The pen pulse: high now, low at Timer2's compare match (CTC, /128 = 8 µs per tick). */
    PORTD = (uint8_t)(PORTD | (1u << PD7));
    TCNT2 = 0;
    OCR2A = pen_ticks;
    TIFR2 = (uint8_t)(1u << OCF2A);
    TCCR2B = (uint8_t)((1u << CS22) | (1u << CS20));
}

ISR(TIMER2_COMPA_vect) {
    PORTD = (uint8_t)(PORTD & ~(1u << PD7));
    TCCR2B = 0;
}

/* µs since boot (wraps after 71 min; only differences are used). */
static uint32_t now_us(void) {
    const uint8_t sreg = SREG;
    cli();
    uint32_t p = periods;
    const uint16_t t = TCNT1;
    if ((TIFR1 & (1u << TOV1)) && t < SERVO_TOP / 2u) p++; /* overflow pending, not yet counted */
    SREG = sreg;
    return p * (uint32_t)ARM_SERVO_PERIOD_US + (uint32_t)(t / ARM_TICKS_PER_US);
}

/* --- Set-point queue ------------------------------------------------------------------------- */
typedef struct queued_setpoint {
    uint32_t t_us;
    uint32_t index; /* bit 31: pen down */
    int32_t q[ARM_JOINTS];
} queued_setpoint;

static queued_setpoint queue[ARM_QUEUE_CAPACITY];
static uint8_t q_head, q_count;
static uint8_t running;          /* a program clock is running */
static uint32_t clock0_us;       /* device µs at program time 0 */
static int32_t hold_q[ARM_JOINTS] = {ARM_HOME_Q1, ARM_HOME_Q2};
static uint8_t hold_pen;
static uint32_t executed_index;
static uint8_t executed_valid;
static uint32_t program_id; /* the host's id of the program executed_index belongs to (DL_MSG_PROGRAM) */

static queued_setpoint* q_at(uint8_t i) { return &queue[(uint8_t)((q_head + i) % ARM_QUEUE_CAPACITY)]; }

static void q_push(const dl_setpoint* sp, uint32_t now) {
    if (!running) {
        running = 1;
        clock0_us = now + (uint32_t)ARM_START_DELAY_US - sp->t_us;
    }
    queued_setpoint* e = q_at(q_count);
    e->t_us = sp->t_us;
    e->index = (sp->index & 0x7FFFFFFFUL) | (sp->pen ? 0x80000000UL : 0UL);
    for (uint8_t j = 0; j < ARM_JOINTS; ++j) e->q[j] = sp->q[j];
    q_count++;
}

static void q_pop(void) {
    q_head = (uint8_t)((q_head + 1u) % ARM_QUEUE_CAPACITY);
    q_count--;
}

/* Joints and pen at program time t: linear between the two set-points around t; before the first one
 * and after the last one the arm holds. Set-points whose successor's time has come are retired. */
static void sample(uint32_t t) {
    while (q_count >= 2 && (int32_t)(t - q_at(1)->t_us) >= 0) {
        q_pop();
    }
    if (q_count == 0) return;
    const queued_setpoint* a = q_at(0);
    if ((int32_t)(t - a->t_us) < 0) return; /* not yet: hold */
    executed_index = a->index & 0x7FFFFFFFUL;
    executed_valid = 1;
    hold_pen = (a->index & 0x80000000UL) ? 1u : 0u;
    if (q_count == 1) {
        for (uint8_t j = 0; j < ARM_JOINTS; ++j) hold_q[j] = a->q[j];
        q_pop(); /* its time has come and nothing follows: it is the new hold position */
        return;
    }
    const queued_setpoint* b = q_at(1);
    const int32_t span = (int32_t)(b->t_us - a->t_us);
    const int32_t dt = (int32_t)(t - a->t_us);
    for (uint8_t j = 0; j < ARM_JOINTS; ++j) {
        hold_q[j] = a->q[j] + (int32_t)(((int64_t)(b->q[j] - a->q[j]) * dt) / span);
    }
}

static uint16_t joint_ticks(const arm_servo_cal* c, int32_t q) {
    int64_t p = c->p0 + ((int64_t)(q - c->a0) * (c->p1 - c->p0)) / (c->a1 - c->a0);
    if (p < c->min_ticks) p = c->min_ticks;
    if (p > c->max_ticks) p = c->max_ticks;
    return (uint16_t)p;
}

/* The calibration in use: the build's defaults until the host sends the machine profile's (DL_MSG_CONFIG). */
static arm_servo_cal cal[ARM_JOINTS] = {ARM_CAL_Q1, ARM_CAL_Q2};
static uint16_t pen_up_us = ARM_PEN_UP_US, pen_down_us = ARM_PEN_DOWN_US;

/* --- Protocol -------------------------------------------------------------------------------- */
static dl_device link;
static uint32_t last_rx_us;

static void send_executed(void) {
    uint8_t rep[6];
    const dl_executed e = {executed_index, (uint8_t)(ARM_QUEUE_CAPACITY - q_count)};
    const size_t n = dl_executed_encode(&e, rep, sizeof rep);
    send_report(rep, n, link.expected_seq);
}

static void safe_stop(void) {
    /* Pen up where the arm stands; forget the queue and the link state, so that the next host
     * starts afresh (sequence 0, a new program clock). What was executed (and of which program) is
     * kept for a host that resumes; a last executed report says it (lost on a cut line, but harmless). */
    if (executed_valid) send_executed();
    hold_pen = 0;
    running = 0;
    q_head = 0;
    q_count = 0;
    dl_device_init(&link);
}

static void send_hello(void) {
    static const char name[] = ARM_FIRMWARE_NAME;
    uint8_t p[4 + sizeof name - 1];
    p[0] = DL_MSG_HELLO;
    p[1] = DL_PROTOCOL_VERSION;
    p[2] = ARM_JOINTS;
    p[3] = ARM_QUEUE_CAPACITY;
    for (uint8_t i = 0; i + 1u < sizeof name; ++i) p[4 + i] = (uint8_t)name[i];
    send_report(p, sizeof p, link.expected_seq);
}

/* The calibration as the host's config message encodes it (pulses in 0.5 µs units = Timer1 ticks). */
static void current_config(dl_config* c) {
    for (uint8_t j = 0; j < ARM_JOINTS; ++j) {
        c->joint[j].q0 = (int32_t)cal[j].a0;
        c->joint[j].pulse0 = (uint16_t)cal[j].p0;
        c->joint[j].q1 = (int32_t)cal[j].a1;
        c->joint[j].pulse1 = (uint16_t)cal[j].p1;
        c->joint[j].pulse_min = (uint16_t)cal[j].min_ticks;
        c->joint[j].pulse_max = (uint16_t)cal[j].max_ticks;
    }
    c->pen_up = (uint16_t)(pen_up_us * 2u);
    c->pen_down = (uint16_t)(pen_down_us * 2u);
}

/* Applies a calibration (refused unless its pulses fit the servo period and the pen timer) and
 * answers with the CRC of what is now held, so the host can check it arrived intact. */
static void apply_config(const uint8_t* payload, size_t n) {
    dl_config c;
    uint8_t status = 1;
    if (dl_config_decode(payload, n, &c) && c.pen_up / 16u < 255u && c.pen_down / 16u < 255u && c.pen_up >= 16u && c.pen_down >= 16u) {
        status = 0;
        for (uint8_t j = 0; j < ARM_JOINTS; ++j) {
            if (c.joint[j].pulse_max > ARM_PULSE_MAX_TICKS) status = 1;
        }
    }
    if (status == 0) {
        for (uint8_t j = 0; j < ARM_JOINTS; ++j) {
            cal[j].a0 = c.joint[j].q0;
            cal[j].p0 = c.joint[j].pulse0;
            cal[j].a1 = c.joint[j].q1;
            cal[j].p1 = c.joint[j].pulse1;
            cal[j].min_ticks = c.joint[j].pulse_min;
            cal[j].max_ticks = c.joint[j].pulse_max;
        }
        pen_up_us = (uint16_t)(c.pen_up / 2u);
        pen_down_us = (uint16_t)(c.pen_down / 2u);
    }
    current_config(&c);
    uint8_t enc[DL_CONFIG_LEN];
    dl_config_encode(&c, enc, sizeof enc);
    const uint16_t crc = dl_crc16(enc, sizeof enc, 0xFFFFu);
    const uint8_t rep[4] = {DL_MSG_CONFIG_ACK, status, (uint8_t)crc, (uint8_t)(crc >> 8)};
    send_report(rep, sizeof rep, link.expected_seq);
}

/* Where the arm stands in which program: the host's basis for a resume. */
static void send_status(void) {
    uint8_t rep[DL_STATUS_LEN];
    const dl_status st = {program_id, (uint8_t)((executed_valid ? DL_STATUS_EXECUTED : 0u) | (running ? DL_STATUS_RUNNING : 0u)),
                          executed_index};
    const size_t n = dl_status_encode(&st, rep, sizeof rep);
    send_report(rep, n, link.expected_seq);
}

/* A program starts (flags 0: forget what was executed) or continues (DL_PROGRAM_RESUME: keep it when
 * the id is the one held). */
static void apply_program(const uint8_t* payload, size_t n) {
    if (n != DL_PROGRAM_LEN) return;
    const uint32_t id = (uint32_t)payload[1] | ((uint32_t)payload[2] << 8) | ((uint32_t)payload[3] << 16) | ((uint32_t)payload[4] << 24);
    if (!((payload[5] & DL_PROGRAM_RESUME) && id == program_id)) executed_valid = 0;
    program_id = id;
}

static void handle_bytes(void) {
    /* Flow control: a frame delivers at most one set-point, so bytes wait in the ring while the
     * queue is full (the host's window then stalls on missing acknowledgements). */
    while (rx_tail != rx_head && q_count < ARM_QUEUE_CAPACITY) {
        const uint8_t b = rx_buf[rx_tail];
        rx_tail = (uint8_t)((rx_tail + 1u) & (RX_SIZE - 1u));
        const uint32_t now = now_us();
        last_rx_us = now;
        dl_device_event ev;
        dl_device_feed(&link, b, &ev);
        if (ev.deliver) {
            dl_setpoint sp;
            if (dl_setpoint_decode(ev.payload, ev.payload_len, &sp) && sp.joints >= ARM_JOINTS) {
                q_push(&sp, now);
            } else if (ev.payload_len == 1 && ev.payload[0] == DL_MSG_HELLO) {
                send_hello(); /* before the acknowledgement, so the host has it when the ACK arrives */
                send_status();
            } else if (ev.payload_len > 0 && ev.payload[0] == DL_MSG_CONFIG) {
                apply_config(ev.payload, ev.payload_len);
            } else if (ev.payload_len > 0 && ev.payload[0] == DL_MSG_PROGRAM) {
                apply_program(ev.payload, ev.payload_len);
            }
        }
        if (ev.reply_len) uart_write(ev.reply, ev.reply_len);
    }
}

int main(void) {
    /* UART 8N1, U2X. U2X before UBRR: the chip reads U2X live, but simavr (1.6) computes its receiver's
     * byte time when UBRR is written, and with U2X still clear it would run at half the rate. */
    UCSR0A = (uint8_t)(1u << U2X0);
    UBRR0H = (uint8_t)(UBRR_VALUE >> 8);
    UBRR0L = (uint8_t)UBRR_VALUE;
    UCSR0C = (uint8_t)((1u << UCSZ01) | (1u << UCSZ00));
    UCSR0B = (uint8_t)((1u << RXEN0) | (1u << TXEN0) | (1u << RXCIE0));

    /* Servo outputs */
    DDRB = (uint8_t)(DDRB | (1u << PB1) | (1u << PB2));
    DDRD = (uint8_t)(DDRD | (1u << PD7));
    OCR1A = joint_ticks(&cal[0], hold_q[0]);
    OCR1B = joint_ticks(&cal[1], hold_q[1]);
    pen_ticks = (uint8_t)(pen_up_us / 8u);
    /* Timer1: mode 14 (fast PWM, TOP = ICR1), non-inverting on OC1A/OC1B, /8 → 0.5 µs ticks, 50 Hz. */
    ICR1 = SERVO_TOP;
    TCCR1A = (uint8_t)((1u << COM1A1) | (1u << COM1B1) | (1u << WGM11));
    TCCR1B = (uint8_t)((1u << WGM13) | (1u << WGM12) | (1u << CS11));
    TIMSK1 = (uint8_t)(1u << TOIE1);
    /* Timer2: CTC on OCR2A, started by Timer1's overflow for each pen pulse. */
    TCCR2A = (uint8_t)(1u << WGM21);
    TIMSK2 = (uint8_t)(1u << OCIE2A);

    dl_device_init(&link);
    sei();
    send_hello();

    uint32_t seen = 0;
    uint8_t report_countdown = ARM_EXECUTED_EVERY;
    for (;;) {
        handle_bytes();
        cli();
        const uint32_t p = periods;
        sei();
        if (p == seen) continue;
        seen = p;
        /* A period just started; its pulse widths are latched. Compute the next period's: OCR1x are
         * double-buffered and take the new value at BOTTOM, i.e. at device time (p + 1) × 20 ms. */
        const uint32_t next_start = (p + 1u) * (uint32_t)ARM_SERVO_PERIOD_US;
        if (running && (int32_t)(now_us() - last_rx_us) > ARM_SILENCE_US) safe_stop();
        if (running) sample(next_start - clock0_us);
        const uint16_t a = joint_ticks(&cal[0], hold_q[0]);
        const uint16_t b = joint_ticks(&cal[1], hold_q[1]);
        pen_ticks = (uint8_t)((hold_pen ? pen_down_us : pen_up_us) / 8u - 1u); /* CTC: N + 1 ticks */
        /* Write OCR1x once this period's pulses have ended. The hardware double-buffers them anyway, but
         * simavr (1.6) applies a fast-PWM compare write at once and would cut the running pulse short. */
        while (TCNT1 < (uint16_t)(PULSE_END_TICKS) && periods == seen) handle_bytes();
        cli();
        OCR1A = a;
        OCR1B = b;
        sei();
        if (running && executed_valid && --report_countdown == 0) {
            report_countdown = ARM_EXECUTED_EVERY;
            send_executed();
        }
    }
}
