// nfhub: the sensor hub of the nfnav console, protocol NFH1 (see ../PROTOCOL.md).
//
// Board: Arduino Uno (ATmega328P, 16 MHz). Sensors:
//   * MPU-9250 on I2C (0x68) with its AK8963 magnetometer (0x0C, reached in bypass mode);
//   * ESP-01 (ESP8266, AT firmware) on SoftwareSerial, RX pin 10 / TX pin 11, 9600 baud,
//     scanning access points with AT+CWLAP.
// Mounting: the MPU-9250 lies flat with its x axis pointing to the robot's front. The
// chip's axes are then x forward, y left, z up; the hub reports body FRD (x forward, y
// right, z down): accelerometer as gravity minus linear acceleration (+g on z at rest),
// gyro as body rates (a counter-clockwise turn seen from above is a negative z rate),
// magnetometer in microtesla, uncorrected (the host calibrates hard iron).
//
// Host link: USB serial at 115200 baud, one checksummed ASCII line per message. The hub
// boots idle, says HELLO, and streams after START; it answers every command with STA.

#include <Arduino.h>
#include <SoftwareSerial.h>
#include <Wire.h>

// ---------------------------------------------------------------- declarations

static void lineBegin(const char *type);
static void lineAddStr(const char *text);
static void lineAddULong(unsigned long value);
static void lineAddFloat(float value, unsigned char decimals);
static void lineSend(bool mayDrop);
static void sendHello();
static void sendStatus();
static void sendError(int code, const char *text);
static void handleHostLine(char *line);
static void pollHost();
static bool imuBegin();
static void imuSample();
static void wifiPoll();
static void wifiLine(char *line);

// ---------------------------------------------------------------- settings and state

static const unsigned long HOST_BAUD = 115200UL;
static const unsigned char PROTOCOL_VERSION = 1;
static const char FIRMWARE[] = "nfhub-uno-1";
static const unsigned char MAX_LINE = 160;
static const float GRAVITY_MPS2 = 9.80665f;
static const float ACCEL_MPS2_PER_LSB = GRAVITY_MPS2 / 16384.0f;  // +-2 g range
static const float GYRO_RADPS_PER_LSB = (250.0f / 32768.0f) * (PI / 180.0f);  // +-250 dps
static const float MAG_UT_PER_LSB = 0.15f;  // AK8963, 16-bit output
static const uint8_t MPU_ADDR = 0x68;
static const uint8_t MAG_ADDR = 0x0C;

SoftwareSerial wifi(10, 11);

static bool running = false;
static float imuRateHz = 50.0f;
static float rssiRateHz = 0.5f;
static unsigned long imuPeriodUs = 20000UL;
static unsigned long nextImuUs = 0;
static unsigned long nextRssiMs = 0;
static unsigned long nextStatusMs = 1000;
static unsigned long dropped = 0;
static bool imuOk = false;
static bool scanning = false;
static float magAdjust[3] = {1.0f, 1.0f, 1.0f};

static char out[MAX_LINE + 8];
static unsigned char outLen = 0;
static char hostIn[MAX_LINE + 1];
static unsigned char hostLen = 0;
static char wifiIn[96];
static unsigned char wifiLen = 0;

// ---------------------------------------------------------------- line building

static void lineAppend(const char *text) {
  while (*text && outLen < MAX_LINE - 4) {
    out[outLen++] = *text++;
  }
}

static void lineBegin(const char *type) {
  outLen = 0;
  out[outLen++] = '$';
  lineAppend(type);
}

static void lineAddStr(const char *text) {
  lineAppend(",");
  lineAppend(text);
}

static void lineAddULong(unsigned long value) {
  char digits[12];
  ultoa(value, digits, 10);
  lineAddStr(digits);
}

static void lineAddFloat(float value, unsigned char decimals) {
  char digits[20];
  dtostrf(value, 1, decimals, digits);
  lineAddStr(digits);
}

// Finish with *CS and a line break; a sample (mayDrop) is dropped rather than blocking
// the loop when the serial transmit buffer has no room for it.
static void lineSend(bool mayDrop) {
  static const char HEX_DIGITS[] = "0123456789ABCDEF";
  uint8_t checksum = 0;
  for (unsigned char i = 1; i < outLen; i++) {
    checksum ^= (uint8_t)out[i];
  }
  out[outLen++] = '*';
  out[outLen++] = HEX_DIGITS[checksum >> 4];
  out[outLen++] = HEX_DIGITS[checksum & 0x0F];
  out[outLen++] = '\n';
  if (mayDrop && Serial.availableForWrite() < outLen) {
    dropped++;
    return;
  }
  Serial.write((const uint8_t *)out, outLen);
}

static void sendHello() {
  lineBegin("HELLO");
  lineAddStr("nfhub");
  lineAddULong(PROTOCOL_VERSION);
  lineAddStr(FIRMWARE);
  lineSend(false);
}

static void sendStatus() {
  lineBegin("STA");
  lineAddULong(millis());
  lineAddStr(running ? "RUN" : "IDLE");
  lineAddFloat(imuRateHz, 2);
  lineAddFloat(rssiRateHz, 2);
  lineAddULong(dropped);
  lineSend(false);
}

static void sendError(int code, const char *text) {
  lineBegin("ERR");
  lineAddULong((unsigned long)code);
  lineAddStr(text);
  lineSend(false);
}

// ---------------------------------------------------------------- host commands

static void setRates(float imuHz, float rssiHz) {
  imuRateHz = imuHz;
  rssiRateHz = rssiHz;
  imuPeriodUs = imuHz > 0.0f ? (unsigned long)(1e6f / imuHz) : 0UL;
  nextImuUs = micros();
  nextRssiMs = millis();
}

static void handleHostLine(char *line) {
  char *star = strrchr(line, '*');
  if (line[0] != '$' || star == NULL || strlen(star) != 3) {
    sendError(3, "not a line");
    return;
  }
  uint8_t checksum = 0;
  for (char *c = line + 1; c < star; c++) {
    checksum ^= (uint8_t)*c;
  }
  if (strtoul(star + 1, NULL, 16) != checksum) {
    sendError(4, "checksum");
    return;
  }
  *star = '\0';
  char *type = strtok(line + 1, ",");
  if (type == NULL) {
    sendError(1, "not a command");
  } else if (strcmp(type, "VER") == 0) {
    sendHello();
  } else if (strcmp(type, "START") == 0) {
    running = true;
    sendStatus();
  } else if (strcmp(type, "STOP") == 0) {
    running = false;
    sendStatus();
  } else if (strcmp(type, "RATE") == 0) {
    char *imu = strtok(NULL, ",");
    char *rssi = strtok(NULL, ",");
    float imuHz = imu ? (float)atof(imu) : -1.0f;
    float rssiHz = rssi ? (float)atof(rssi) : -1.0f;
    if (imuHz < 0.0f || imuHz > 200.0f || rssiHz < 0.0f || rssiHz > 10.0f) {
      sendError(2, "rates must be 0..200 Hz and 0..10 Hz");
    } else {
      setRates(imuHz, rssiHz);
      sendStatus();
    }
  } else {
    sendError(1, "not a command");
  }
}

static void pollHost() {
  while (Serial.available() > 0) {
    char c = (char)Serial.read();
    if (c == '\r') {
      continue;
    }
    if (c == '\n') {
      hostIn[hostLen] = '\0';
      if (hostLen > 0) {
        handleHostLine(hostIn);
      }
      hostLen = 0;
    } else if (c == '$') {
      hostLen = 0;  // a new line starts: drop anything before it
      hostIn[hostLen++] = c;
    } else if (hostLen < MAX_LINE) {
      hostIn[hostLen++] = c;
    } else {
      hostLen = 0;  // overlong: resynchronise on the next '$'
    }
  }
}

// ---------------------------------------------------------------- IMU (MPU-9250 + AK8963)

static void writeRegister(uint8_t address, uint8_t reg, uint8_t value) {
  Wire.beginTransmission(address);
  Wire.write(reg);
  Wire.write(value);
  Wire.endTransmission();
}

static bool readRegisters(uint8_t address, uint8_t reg, uint8_t count, uint8_t *data) {
  Wire.beginTransmission(address);
  Wire.write(reg);
  if (Wire.endTransmission(false) != 0) {
    return false;
  }
  if (Wire.requestFrom(address, count) != count) {
    return false;
  }
  for (uint8_t i = 0; i < count; i++) {
    data[i] = (uint8_t)Wire.read();
  }
  return true;
}

static bool imuBegin() {
  uint8_t who = 0;
  if (!readRegisters(MPU_ADDR, 0x75, 1, &who) || (who != 0x71 && who != 0x73)) {
    return false;
  }
  writeRegister(MPU_ADDR, 0x6B, 0x01);  // wake, PLL clock
  delay(10);
  writeRegister(MPU_ADDR, 0x1A, 0x03);  // gyro low-pass 41 Hz
  writeRegister(MPU_ADDR, 0x1B, 0x00);  // gyro +-250 dps
  writeRegister(MPU_ADDR, 0x1C, 0x00);  // accel +-2 g
  writeRegister(MPU_ADDR, 0x1D, 0x03);  // accel low-pass 41 Hz
  writeRegister(MPU_ADDR, 0x37, 0x02);  // I2C bypass: the AK8963 appears on the bus
  writeRegister(MAG_ADDR, 0x0A, 0x0F);  // fuse ROM access, for the sensitivity adjustment
  delay(10);
  uint8_t asa[3];
  if (readRegisters(MAG_ADDR, 0x10, 3, asa)) {
    for (uint8_t i = 0; i < 3; i++) {
      magAdjust[i] = ((float)asa[i] - 128.0f) / 256.0f + 1.0f;
    }
  }
  writeRegister(MAG_ADDR, 0x0A, 0x00);
  delay(10);
  writeRegister(MAG_ADDR, 0x0A, 0x16);  // 16-bit, continuous 100 Hz
  return true;
}

static int16_t bigEndian(const uint8_t *p) { return (int16_t)(((uint16_t)p[0] << 8) | p[1]); }
static int16_t littleEndian(const uint8_t *p) { return (int16_t)(((uint16_t)p[1] << 8) | p[0]); }

static void imuSample() {
  uint8_t raw[14];
  uint8_t mag[7];
  if (!readRegisters(MPU_ADDR, 0x3B, 14, raw)) {
    dropped++;
    return;
  }
  // The chip reads specific force in x-forward, y-left, z-up; gravity minus linear
  // acceleration in FRD is its negative with y and z flipped: (-x, +y, +z).
  float ax = -bigEndian(raw + 0) * ACCEL_MPS2_PER_LSB;
  float ay = bigEndian(raw + 2) * ACCEL_MPS2_PER_LSB;
  float az = bigEndian(raw + 4) * ACCEL_MPS2_PER_LSB;
  float gx = bigEndian(raw + 8) * GYRO_RADPS_PER_LSB;
  float gy = -bigEndian(raw + 10) * GYRO_RADPS_PER_LSB;
  float gz = -bigEndian(raw + 12) * GYRO_RADPS_PER_LSB;
  float mx = 0.0f, my = 0.0f, mz = 0.0f;
  // ST2 (the 7th byte) must be read to release the next measurement.
  if (readRegisters(MAG_ADDR, 0x03, 7, mag)) {
    // AK8963 axes: x = chip y, y = chip x, z = -chip z; then to FRD (x, -y, -z).
    float kx = littleEndian(mag + 0) * MAG_UT_PER_LSB * magAdjust[0];
    float ky = littleEndian(mag + 2) * MAG_UT_PER_LSB * magAdjust[1];
    float kz = littleEndian(mag + 4) * MAG_UT_PER_LSB * magAdjust[2];
    mx = ky;
    my = -kx;
    mz = kz;
  }
  lineBegin("IMU");
  lineAddULong(millis());
  lineAddFloat(ax, 4);
  lineAddFloat(ay, 4);
  lineAddFloat(az, 4);
  lineAddFloat(gx, 5);
  lineAddFloat(gy, 5);
  lineAddFloat(gz, 5);
  lineAddFloat(mx, 2);
  lineAddFloat(my, 2);
  lineAddFloat(mz, 2);
  lineSend(true);
}

// ---------------------------------------------------------------- RSSI (ESP-01, AT+CWLAP)

// With AT+CWLAPOPT=0,6 each access point comes back as +CWLAP:("ssid",-61).
static void wifiLine(char *line) {
  if (strncmp(line, "+CWLAP:(\"", 9) == 0) {
    char *ssid = line + 9;
    char *quote = strchr(ssid, '"');
    if (quote == NULL || quote[1] != ',') {
      return;
    }
    *quote = '\0';
    long dbm = strtol(quote + 2, NULL, 10);
    // An SSID becomes a protocol id: other characters turn into '_', at most 32.
    char id[33];
    unsigned char n = 0;
    for (char *c = ssid; *c && n < 32; c++) {
      bool ok = isalnum(*c) || *c == '_' || *c == '-' || *c == ':' || *c == '.';
      id[n++] = ok ? *c : '_';
    }
    id[n] = '\0';
    if (n == 0 || !running || rssiRateHz <= 0.0f) {
      return;
    }
    lineBegin("RSSI");
    lineAddULong(millis());
    lineAddStr(id);
    char digits[12];
    ltoa(dbm, digits, 10);
    lineAddStr(digits);
    lineSend(true);
  } else if (strcmp(line, "OK") == 0 || strcmp(line, "ERROR") == 0) {
    scanning = false;
  }
}

static void wifiPoll() {
  while (wifi.available() > 0) {
    char c = (char)wifi.read();
    if (c == '\r') {
      continue;
    }
    if (c == '\n') {
      wifiIn[wifiLen] = '\0';
      wifiLine(wifiIn);
      wifiLen = 0;
    } else if (wifiLen < sizeof(wifiIn) - 1) {
      wifiIn[wifiLen++] = c;
    }
  }
  unsigned long now = millis();
  if (running && rssiRateHz > 0.0f && !scanning && (long)(now - nextRssiMs) >= 0) {
    wifi.print(F("AT+CWLAP\r\n"));
    scanning = true;
    nextRssiMs = now + (unsigned long)(1000.0f / rssiRateHz);
  }
}

// ---------------------------------------------------------------- Arduino entry points

void setup() {
  Serial.begin(HOST_BAUD);
  Wire.begin();
  Wire.setClock(400000UL);
  wifi.begin(9600);
  wifi.print(F("AT+CWMODE=1\r\n"));
  delay(50);
  wifi.print(F("AT+CWLAPOPT=0,6\r\n"));
  imuOk = imuBegin();
  if (!imuOk) {
    sendError(10, "no MPU-9250 on I2C");
  }
  setRates(imuRateHz, rssiRateHz);
  sendHello();
}

void loop() {
  pollHost();
  wifiPoll();
  unsigned long nowUs = micros();
  if (running && imuOk && imuPeriodUs > 0 && (long)(nowUs - nextImuUs) >= 0) {
    nextImuUs += imuPeriodUs;
    if ((long)(nowUs - nextImuUs) > (long)imuPeriodUs) {
      nextImuUs = nowUs + imuPeriodUs;  // fell behind: skip rather than burst
    }
    imuSample();
  }
  unsigned long nowMs = millis();
  if ((long)(nowMs - nextStatusMs) >= 0) {
    nextStatusMs += 1000UL;
    sendStatus();
  }
}
