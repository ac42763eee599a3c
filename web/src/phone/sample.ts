// The phone page's message (core/drivers/hub/phone.py has the format, the units and the
// frames): browser units and the device frame as the events give them; the server converts.

export type Vec3 = [number, number, number];

export interface PhoneSample {
  type: "imu";
  t_ms: number;
  accel_mps2: Vec3;
  rotation_rate_dps: Vec3; // alpha (about z), beta (about x), gamma (about y)
  mag_ut: Vec3 | null;
  heading_deg: number | null; // clockwise from magnetic north
}

interface MotionLike {
  timeStamp: number;
  accelerationIncludingGravity: { x: number | null; y: number | null; z: number | null } | null;
  rotationRate: { alpha: number | null; beta: number | null; gamma: number | null } | null;
}

/** The message for one devicemotion event, or null when the event lacks a sensor. */
export function sampleOf(
  ev: MotionLike,
  timeOriginMs: number,
  mag: Vec3 | null,
  headingDeg: number | null,
): PhoneSample | null {
  const a = ev.accelerationIncludingGravity;
  const r = ev.rotationRate;
  if (a === null || r === null) return null;
  const accel = [a.x, a.y, a.z];
  const rate = [r.alpha, r.beta, r.gamma];
  if (![...accel, ...rate].every((v) => typeof v === "number" && Number.isFinite(v))) return null;
  return {
    type: "imu",
    t_ms: timeOriginMs + ev.timeStamp,
    accel_mps2: accel as Vec3,
    rotation_rate_dps: rate as Vec3,
    mag_ut: mag,
    heading_deg: headingDeg,
  };
}

/** Compass heading (clockwise from north, degrees) of an absolute orientation event's alpha
 * (counter-clockwise), or iOS's webkitCompassHeading as it is. */
export function headingOf(alpha: number | null, absolute: boolean, webkit?: number): number | null {
  if (typeof webkit === "number" && Number.isFinite(webkit)) return webkit;
  if (!absolute || alpha === null || !Number.isFinite(alpha)) return null;
  return (360 - alpha) % 360;
}
