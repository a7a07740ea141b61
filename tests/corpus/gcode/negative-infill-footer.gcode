G28
; aggfab thermal input = {"infill_density":-1.0,"solid_fraction":0.6,"extruded_volume_mm3":604.9,"part_volume_mm3":1000.0,"wall_classes":[{"thickness_mm":5.0,"volume_fraction":1.0,"infilled":true,"volume_mm3":604.9}]}
