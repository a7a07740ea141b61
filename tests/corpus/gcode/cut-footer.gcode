G28
; aggfab thermal input = {"infill_density":0.5,"solid_fraction":0.6,"extruded
