// The uPlot set-up every membership chart shares (the Behaviours and Tuning panels): the
// input on x, mu on a fixed [0, 1.05] y, no legend or cursor (the panels draw their own key).
import type uPlot from "uplot";

export const PLOT_WIDTH_PX = 380;
export const PLOT_HEIGHT_PX = 120;

export function membershipOptions(title: string, series: uPlot.Series[], extra: Partial<uPlot.Options> = {}): uPlot.Options {
  return {
    title,
    width: PLOT_WIDTH_PX,
    height: PLOT_HEIGHT_PX,
    scales: { x: { time: false }, y: { range: [0, 1.05] } },
    legend: { show: false },
    cursor: { show: false },
    series,
    ...extra,
  };
}
