# Beyond the paper: the paper's six methods and three costs, plus the census and AD-Census costs,
# SGM and MGM (with their refinement: left-right check, speckles, region voting, fill, median),
# cross-based local stereo (crossbased: CBCA crosses, then the same refinement) and the OpenCV
# references (cv2.StereoBM, cv2.StereoSGBM with their own "native" costs), on the default
# config's embedded scenes. Each method runs with the costs it accepts (`stereomatch methods`);
# Table 3 and the claims keep the paper's methods and costs, the references and extensions
# appear in scores.csv, the per-image figure, the heatmap and the report.
#   snakemake --cores 2 --configfile config/extended.yaml
methods: [bm, bmdp, bp, gf, hog, dwac, sgm, mgm, crossbased, opencv_bm, opencv_sgbm]
costs: [sad, mse, ncc, census, adcensus, native]
