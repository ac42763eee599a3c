// The colours of the recordings replayed: the map's trails, its legend, the timeline's legend.
export const PRIMARY_COLOUR = "#1d3557";
export const OTHER_COLOUR = "#f77f00";
