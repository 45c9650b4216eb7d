# Per motion: web videos (H.264 MP4, faststart) with faces blurred, posters, thumbnail strips.


rule video_motion:
    input:
        manifest=LAYOUT.manifest("{motion}"),
    output:
        table=LAYOUT.motion_table("{motion}", "videos"),
        folder=directory(LAYOUT.videos("{motion}")),
        status=LAYOUT.status("{motion}", "video"),
    params:
        timeout_s=OPTIONS.stage_timeout_s,
        options=OPTIONS.video,
    log:
        LAYOUT.log("video", "{motion}.log"),
    benchmark:
        LAYOUT.benchmark("video", "{motion}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/video.py"
