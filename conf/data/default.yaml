# Where the human-performance files are read from. Defaults point at the synthetic population
# (`python -m vip.data.generate`); point them at the real files to switch, e.g.
#   data.mars.path=/real/data_all.csv data.mars.proficiency_path=/real/overall_proficiency.csv
mars:
  path: outputs/data/mars/data_all.csv                         # MARS raw (degrees) or data_all_radians.csv
  proficiency_path: outputs/data/mars/overall_proficiency.csv  # ppt_id, overall_proficiency
  rate_hz: 50.0
vip:
  path: outputs/data/vip/vip_data_all.csv
  proficiency_path: outputs/data/vip/vip_overall_proficiency.csv
  rate_hz: 200.0
